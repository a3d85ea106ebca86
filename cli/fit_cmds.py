"""`sysid fit` and `sysid export`."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from sysid_cli.common import JointsOpt, JsonOpt, LockOpt, MotorsOpt, RobotArg, load_robot_from_cli, print_json

__all__ = ["register"]


def fit(
    robot: RobotArg,
    datasets: Annotated[list[Path], typer.Argument(help="Recordings (.mcap) or directories of them to fit on.")],
    output: Annotated[Path, typer.Option("-o", "--output", help="params.json to write.")] = Path("params.json"),
    validate: Annotated[list[Path] | None, typer.Option("--validate", help="Recording to evaluate on (repeatable).")] = None,
    motors: MotorsOpt = None,
    joints: JointsOpt = None,
    lock: LockOpt = None,
    bounds: Annotated[str, typer.Option(help="Bounds: none (friction and armature >= 0 only), a box around nominal "
                                             "(30%) or a YAML/JSON bounds file.")] = "none",
    prior: Annotated[str, typer.Option(help="Prior toward the nominal model: auto (weight by cross-validation on "
                                            "the training data), 0 (none) or a weight.")] = "auto",
    solver: Annotated[str, typer.Option(help="QP solver: qpoases, osqp, proxqp, daqp, highs.")] = "qpoases",
    weighting: Annotated[str, typer.Option(help="none (OLS, eq. 7) or wls (per-joint noise weighting).")] = "none",
    consistency: Annotated[str, typer.Option(help="lmi (every link physically consistent) or none.")] = "lmi",
    friction: Annotated[str, typer.Option(help="Friction terms per joint: viscous,coulomb[,offset][,armature]; "
                                               "or JOINT=terms;JOINT=terms.")] = "viscous,coulomb",
    cutoff: Annotated[str, typer.Option(help="Low-pass cut-off [Hz], auto (chosen by cross-validation over time "
                                             "blocks of the training data) or rate (20 Hz at 100 Hz, 40 Hz at "
                                             "1 kHz).")] = "auto",
    decimate: Annotated[int | None, typer.Option(help="Keep every k-th sample after filtering.")] = None,
    velocity: Annotated[str | None, typer.Option(help="differentiate (from position) or measured.")] = None,
    torque_filter: Annotated[str | None, typer.Option("--torque-filter",
                                                      help="parallel (default), direct or none.")] = None,
    regularization: Annotated[float, typer.Option(help="Pull toward nominal of unidentifiable directions "
                                                       "(relative).")] = 1e-6,
    workers: Annotated[int, typer.Option(help="Processes for the regressor accumulation.")] = 1,
    scheduler: Annotated[str | None, typer.Option(help="Accumulate on Dask: 'local' (a LocalCluster of --workers "
                                                       "processes) or a scheduler address tcp://HOST:PORT; "
                                                       "needs the [dask] extra.")] = None,
    json_out: JsonOpt = False,
) -> None:
    """Identify inertial and friction parameters with the bounded QP of eq. 7 and write params.json."""
    from sysid.estimation import FitOptions, FitSettings, parse_friction_option, parse_number_or, run_fit

    spec = load_robot_from_cli(robot, motors, joints, lock)
    settings = FitSettings(
        options=FitOptions(solver=solver, weighting=weighting, consistency=consistency, regularization=regularization),
        bounds=bounds, prior=parse_number_or("--prior", prior, "auto"), friction=parse_friction_option(friction, spec.joints),
        cutoff_hz=None if cutoff == "rate" else parse_number_or("--cutoff", cutoff, "auto"), decimate=decimate,
        velocity=velocity, torque=torque_filter, workers=workers, scheduler=scheduler,
    )
    summary = run_fit(spec, datasets, validate or [], settings, output, progress=not json_out)
    if json_out:
        print_json(summary)
    else:
        typer.echo(summary["text"])


def export(
    params: Annotated[Path, typer.Argument(help="params.json written by sysid fit.")],
    fmt: Annotated[str, typer.Option("--format", help="json, yaml or urdf.")] = "json",
    output: Annotated[Path, typer.Option("-o", "--output", help="File to write.")] = Path("params.out"),
    json_out: JsonOpt = False,
) -> None:
    """Export identified parameters as JSON, YAML or an identified URDF."""
    from sysid.export import export_params

    summary = export_params(params, fmt, output)
    if json_out:
        print_json(summary)
    else:
        typer.echo(f"wrote {summary['output']} ({summary['format']})")


def register(app: typer.Typer) -> None:
    """Add the fit and export commands."""
    app.command("fit")(fit)
    app.command("export")(export)
