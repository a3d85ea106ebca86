"""`sysid demo` and `sysid report`: the whole pipeline on ever6, and the HTML review of a run folder."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from sysid_cli.common import JsonOpt, QuietOpt, print_json

__all__ = ["register"]


def demo(
    output: Annotated[Path, typer.Option("-o", "--output", help="Folder to create (a previous demo folder is "
                                                                "replaced).")] = Path("sysid-demo"),
    time_limit: Annotated[float, typer.Option("--time-limit", help="Wall-time safety limit of the optimised "
                                                                   "excitation, s (cuts it short with a "
                                                                   "warning).")] = 300.0,
    max_iter: Annotated[int, typer.Option("--max-iter", help="Iterations of the excitation optimiser: the stopping "
                                                             "rule, so two demos give the same files.")] = 30,
    periods: Annotated[int, typer.Option(help="Whole periods of each excitation (5 = 24 s recordings).")] = 5,
    quick: Annotated[bool, typer.Option("--quick", help="Short run for tests: 2 periods, 5 optimiser iterations, "
                                                        "short scenarios.")] = False,
    gain: Annotated[float, typer.Option(help="Observer gain L [1/s] of the replay and the scenarios.")] = 50.0,
    pdf: Annotated[bool, typer.Option("--pdf", help="Also write report.pdf (the report's figures).")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress lines on stderr (warnings and errors stay).")] = False,
    json_out: JsonOpt = False,
) -> None:
    """Run the whole pipeline on the bundled ever6: excite, record, fit, export, replay, scenarios, report."""
    from sysid.atomic import check_output
    from sysid.pipeline.demo import DemoSpec, run_demo
    from sysid.progress import StageProgress

    check_output(output, folder=True)
    spec = DemoSpec(output=output, time_limit_s=time_limit, max_iter=max_iter, periods=periods, quick=quick, observer_gain=gain, pdf=pdf)
    result = run_demo(spec, StageProgress(total=0, stream=None if quiet else sys.stderr))
    if json_out:
        print_json(result.summary())
    else:
        typer.echo(result.text())


def report(
    folder: Annotated[Path, typer.Argument(help="Run folder: what sysid demo or your commands wrote (params.json, "
                                                "traj.json, .mcap files).")],
    output: Annotated[Path, typer.Option("-o", "--output", help="HTML file to write.")] = Path("report.html"),
    pdf: Annotated[bool, typer.Option("--pdf", help="Also write the figures as a PDF beside the HTML "
                                                    "(same name, .pdf).")] = False,
    quiet: QuietOpt = False,
    json_out: JsonOpt = False,
) -> None:
    """Write one self-contained HTML report (figures embedded) of a run folder."""
    from sysid.atomic import check_output
    from sysid.report import write_report

    check_output(output, example="report.html")
    if pdf:
        check_output(output.with_suffix(".pdf"))
    from sysid.progress import command_progress

    with command_progress("report", quiet=quiet or json_out).stage("report", f"write {output.name} of {folder}"):
        written = write_report(folder, output, pdf=output.with_suffix(".pdf") if pdf else None)
    for line in written.warnings:
        sys.stderr.write(f"sysid: warning: {line}\n")
    if json_out:
        print_json(written.summary())
        return
    typer.echo(f"wrote {written.html} ({len(written.figure_ids)} figures)" +
               (f" and {written.pdf}" if written.pdf else ""))


def register(app: typer.Typer) -> None:
    """Add the demo and report commands."""
    app.command("demo")(demo)
    app.command("report")(report)
