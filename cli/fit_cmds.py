"""`sysid fit` and `sysid export`."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from sysid_cli.common import JointsOpt, JsonOpt, LockOpt, MotorsOpt, RobotArg, load_robot_from_cli, print_json

__all__ = ["default_export_path", "register", "warn_partials"]


def fit(
    robot: RobotArg,
    datasets: Annotated[list[Path], typer.Argument(help="Recordings (.mcap) or directories of them to fit on.")],
    output: Annotated[Path, typer.Option("-o", "--output", help="params.json to write.")] = Path("params.json"),
    validate: Annotated[list[Path] | None, typer.Option("--validate", help="Recording to evaluate on (repeatable).")] = None,
    motors: MotorsOpt = None,
    joints: JointsOpt = None,
    lock: LockOpt = None,
    bounds: Annotated[str, typer.Option(help="Bounds: a fraction around nominal (30%) or a YAML/JSON bounds file.")] = "30%",
    solver: Annotated[str, typer.Option(help="QP solver: qpoases, osqp, proxqp, daqp, highs.")] = "qpoases",
    weighting: Annotated[str, typer.Option(help="none (OLS, eq. 7) or wls (per-joint noise weighting).")] = "none",
    consistency: Annotated[str, typer.Option(help="none or lmi (every link physically consistent).")] = "none",
    friction: Annotated[str, typer.Option(help="Friction terms per joint: viscous,coulomb[,offset][,armature]; "
                                               "or JOINT=terms;JOINT=terms.")] = "viscous,coulomb",
    cutoff: Annotated[float | None, typer.Option(help="Low-pass cut-off [Hz] (default by rate: 20 Hz at 100 Hz, "
                                                      "40 Hz at 1 kHz).")] = None,
    decimate: Annotated[int | None, typer.Option(help="Keep every k-th sample after filtering.")] = None,
    velocity: Annotated[str | None, typer.Option(help="differentiate (from position) or measured.")] = None,
    torque_filter: Annotated[str | None, typer.Option("--torque-filter",
                                                      help="parallel (default), direct or none.")] = None,
    regularization: Annotated[float, typer.Option(help="Pull toward nominal of unidentifiable directions "
                                                       "(relative).")] = 1e-6,
    workers: Annotated[int, typer.Option(help="Processes for the regressor accumulation.")] = 1,
    scheduler: Annotated[str | None, typer.Option(help="Accumulate on Dask: 'local' (a LocalCluster of --workers "
                                                       "processes) or a scheduler address tcp://HOST:PORT; "
                                                       "needs the \\[dask] extra.")] = None,
    json_out: JsonOpt = False,
) -> None:
    """Identify inertial and friction parameters with the bounded QP of eq. 7 and write params.json."""
    from sysid.atomic import check_output
    from sysid.estimation import FitOptions, FitSettings, parse_friction_option, run_fit

    warn_partials(list(datasets) + list(validate or ()))
    check_output(output, inputs=tuple(datasets) + tuple(validate or ()), example="params.json")
    spec = load_robot_from_cli(robot, motors, joints, lock)
    settings = FitSettings(
        options=FitOptions(solver=solver, weighting=weighting, consistency=consistency, regularization=regularization),
        bounds=bounds, friction=parse_friction_option(friction, spec.joints), cutoff_hz=cutoff, decimate=decimate,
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
    output: Annotated[Path | None, typer.Option("-o", "--output", help="File to write (default: beside PARAMS, "
                                                 "named for the format: params.yaml, params_identified.urdf, "
                                                 "params_export.json).")]
    = None,
    json_out: JsonOpt = False,
) -> None:
    """Export identified parameters as JSON, YAML or an identified URDF."""
    from sysid.atomic import check_output
    from sysid.export import export_params

    output = check_output(default_export_path(params, fmt) if output is None else output, inputs=(params,),
                          example=default_export_path(params, fmt).name)
    summary = export_params(params, fmt, output)
    if json_out:
        print_json(summary)
    else:
        typer.echo(f"wrote {summary['output']} ({summary['format']})")


def warn_partials(paths: list[Path]) -> None:
    """One warning per killed recording (``.partial``) in the given folders: it is not fitted."""
    import sys

    from sysid.dataset import find_partials

    for folder in paths:
        if folder.is_dir():
            for partial in find_partials(folder):
                name = partial.name.removesuffix(".partial")
                sys.stderr.write(f"sysid: warning: {partial} is a killed recording, not fitted; save it with "
                                 f"`sysid recover {partial} -o {partial.with_name(name)}`\n")


def default_export_path(params: Path, fmt: str) -> Path:
    """Where ``sysid export`` writes without ``-o``: beside the params file, named for the format."""
    name = {"yaml": f"{params.stem}.yaml", "urdf": f"{params.stem}_identified.urdf"}.get(fmt, f"{params.stem}.json")
    if name == params.name:  # never the input itself (params.json -> json, params.yaml -> yaml)
        name = f"{params.stem}_export{params.suffix}"
    return params.with_name(name)


def register(app: typer.Typer) -> None:
    """Add the fit and export commands."""
    app.command("fit")(fit)
    app.command("export")(export)
