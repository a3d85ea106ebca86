"""`sysid bench`: the hot paths against their bare-pinocchio floors, on this machine."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated

import typer

from sysid_cli.common import JsonOpt, print_json

__all__ = ["register"]


def bench(
    quick: Annotated[bool, typer.Option("--quick", help="Skip the peak-memory fits of a 1 h and a 4 h log (take minutes).")] = False,
    repeats: Annotated[int, typer.Option(help="Timings per measurement; the minimum is reported.")] = 3,
    output: Annotated[Path | None, typer.Option("-o", "--output", help="Also write the JSON report to this file.")] = None,
    workdir: Annotated[Path | None, typer.Option(help="Keep the generated logs here (default: a temporary folder).")] = None,
    whole_job: Annotated[bool, typer.Option("--whole-job", help=(
        "Only the whole job: CSV -> params.json for a 7-DOF example-robot-data arm (30 s at 100 Hz) in one "
        "`sysid fit` process, against the bare pinocchio + lstsq OLS floor (and FIGAROH when installed)."))] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress lines on stderr.")] = False,
    json_out: JsonOpt = False,
) -> None:
    """Measure regressor accumulation, observer replay, QP, simulator and fit against their floors."""
    from sysid.atomic import atomic_write_text
    from sysid.bench import run_bench, sizes_from_env
    from sysid.jsonable import to_jsonable

    from sysid.atomic import check_output

    if output is not None:
        check_output(output, example="bench.json")

    def progress(step: str) -> None:
        if sys.stderr.isatty() and not (json_out or quiet):
            sys.stderr.write(f"bench: {step}...\n")

    if whole_job:
        from sysid.bench import run_whole_job

        data = run_whole_job(repeats=repeats, workdir=workdir, progress=progress)
        if output is not None:
            atomic_write_text(output, json.dumps(to_jsonable(data), indent=2) + "\n")
        if json_out:
            print_json(data)
        else:
            typer.echo(f"whole job (CSV -> params.json, 7-DOF, {data['job']['log_s']:g} s at 100 Hz): sysid "
                       f"{data['sysid_seconds']:.2f} s (cold {data['sysid_cold_seconds']:.2f} s), OLS floor "
                       f"{data['ols_floor_seconds']:.2f} s: ratio {data['whole_job_ratio_vs_ols']:.2f} (target <= "
                       f"{data['target_ratio_vs_ols']:g}: {'met' if data['target_met'] else 'NOT met'}); "
                       + (f"FIGAROH {data['figaroh_seconds']:.2f} s: ratio {data['whole_job_ratio_vs_figaroh']:.2f} "
                          f"(target <= {data['target_ratio_vs_figaroh']:g})" if data["figaroh_seconds"] is not None
                          else f"FIGAROH: {data['figaroh']}"))
        return
    report = run_bench(quick=quick, sizes=sizes_from_env(repeats), workdir=workdir, progress=progress)
    data = report.to_dict()
    if output is not None:
        atomic_write_text(output, json.dumps(to_jsonable(data), indent=2) + "\n")
    if json_out:
        print_json(data)
    else:
        typer.echo(report.text())


def register(app: typer.Typer) -> None:
    """Add the bench command."""
    app.command("bench")(bench)
