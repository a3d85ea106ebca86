"""`sysid fit` and `sysid export`."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

import typer

from sysid_cli.common import (GOAL_MISSED, JointsOpt, JsonOpt, LockOpt, MotorsOpt, PackageDirOpt, RobotArg,
                              load_robot_from_cli, print_json)
from sysid_cli.log_options import (AngleUnitOpt, ColumnsOpt, CurrentFromOpt, CurrentOpt, CurrentUnitOpt, DelimiterOpt,
                                   DropNonfiniteOpt, EffortUnitOpt, FormatOpt, InterpOpt, JointMapOpt, MappingOpt,
                                   MaxGapOpt, NoHeaderOpt, PositionOpt, RateOpt, StampOpt, StrictOpt, TimeColOpt,
                                   TimeUnitOpt, TopicOpt, TorqueOpt, JointTorqueOpt, log_mapping_from_cli)

__all__ = ["default_export_path", "register", "warn_partials"]


def fit(
    robot: RobotArg,
    datasets: Annotated[list[Path], typer.Argument(help="Recordings (.mcap) or directories of them, or CSV logs "
                                                        "(.csv, .csv.gz) and ROS 2 bags read directly, to fit on.")],
    output: Annotated[Path, typer.Option("-o", "--output", help="params.json to write.")] = Path("params.json"),
    validate: Annotated[list[Path] | None, typer.Option("--validate", help="Recording to evaluate on (repeatable).")] = None,
    motors: MotorsOpt = None,
    joints: JointsOpt = None,
    lock: LockOpt = None,
    bounds: Annotated[str, typer.Option(help="Bounds: none (friction and armature >= 0 only), a box around nominal "
                                             "(30%) or a YAML/JSON bounds file.")] = "none",
    prior: Annotated[str, typer.Option(help="Prior toward the nominal model: auto (weight by cross-validation on "
                                            "the training data), 0 (none) or a weight.")] = "auto",
    prior_metric: Annotated[Literal["auto", "euclidean", "entropic"], typer.Option(
        "--prior-metric", help="Distance of the prior: euclidean (per parameter, one scale per kind), entropic "
                               "(each link's log-det divergence from its nominal pseudo-inertia: frame-invariant, "
                               "physically consistent without the LMI step; --prior auto then chooses its weight "
                               "and the cut-off together by cross-validation over held-out files and time blocks) "
                               "or auto (entropic where the training data move a joint one way only, else "
                               "euclidean).")] = "auto",
    solver: Annotated[Literal["active-set", "qpoases", "osqp", "proxqp", "daqp", "highs"], typer.Option(
        help="QP solver: active-set (numpy, exact on the box; qpOASES where it cannot decide) or a CasADi "
             "conic solver.")] = "active-set",
    weighting: Annotated[Literal["none", "wls"], typer.Option(help="none (OLS, eq. 7) or wls (per-joint noise weighting).")] = "none",
    consistency: Annotated[Literal["lmi", "none"], typer.Option(help="lmi (every link physically consistent) or none.")] = "lmi",
    friction: Annotated[str, typer.Option(help="Friction terms per joint: viscous,coulomb[,offset][,armature]"
                                               "[,stribeck][,load] (load: Coulomb friction proportional to the nominal "
                                               "gravity torque) or viscous,asymmetric (replaces coulomb and offset); "
                                               "JOINT=terms;JOINT=terms; or auto[,armature] (each joint's set "
                                               "chosen by cross-validation on the training data).")
                        ] = "viscous,coulomb",
    stribeck_velocity: Annotated[float | None, typer.Option(
        "--stribeck-velocity", help="Stribeck velocity of the stribeck term [rad/s] (default 0.1).")] = None,
    cutoff: Annotated[str, typer.Option(help="Low-pass cut-off [Hz], auto (chosen by cross-validation over time "
                                             "blocks of the training data) or rate (20 Hz at 100 Hz, 40 Hz at "
                                             "1 kHz).")] = "auto",
    delay: Annotated[str, typer.Option(help="Delay of the torque (current) channel behind the kinematics: auto "
                                           "(one delay for the logs, searched to ±20 ms and kept only when it "
                                           "improves the cross-validated fit on every held-out fold), off (none) "
                                           "or seconds, e.g. 0.002.")] = "auto",
    decimate: Annotated[int | None, typer.Option(help="Keep every k-th sample after filtering.")] = None,
    velocity: Annotated[Literal["differentiate", "measured"] | None, typer.Option(help="differentiate (from position, default) or measured.")] = None,
    torque_filter: Annotated[Literal["parallel", "direct", "none"] | None, typer.Option(
        "--torque-filter", help="Torque filtering: parallel (default; as the regressor), direct or none.")] = None,
    regularization: Annotated[float, typer.Option(help="Pull toward nominal of unidentifiable directions "
                                                       "(relative).")] = 1e-6,
    workers: Annotated[str, typer.Option(help="Processes for the regressor accumulation: 'auto' (one per usable "
                                              "core; one process for a one-window log) or a number.")] = "auto",
    scheduler: Annotated[str | None, typer.Option(help="Accumulate on Dask: 'local' (a LocalCluster of --workers "
                                                       "processes) or a scheduler address tcp://HOST:PORT; "
                                                       "needs the [dask] extra.")] = None,
    # --- Inputs: CSV logs and bags read directly, with the options of `sysid import` (or --mapping FILE) ---
    mapping: MappingOpt = None,
    fmt: FormatOpt = None,
    joint_map: JointMapOpt = None,
    strict: StrictOpt = False,
    rate: RateOpt = None,
    max_gap: MaxGapOpt = None,
    interp: InterpOpt = None,
    drop_nonfinite: DropNonfiniteOpt = False,
    time_col: TimeColOpt = None,
    time_unit: TimeUnitOpt = None,
    angle_unit: AngleUnitOpt = None,
    position: PositionOpt = None,
    log_velocity: Annotated[str | None, typer.Option(
        "--log-velocity", rich_help_panel="Import (how a log maps onto the robot)",
        help="CSV: velocity column template (import's --velocity; fit's --velocity picks the preprocessing).")] = None,
    current: CurrentOpt = None,
    torque: TorqueOpt = None,
    joint_torque: JointTorqueOpt = None,
    current_unit: CurrentUnitOpt = None,
    no_header: NoHeaderOpt = False,
    columns: ColumnsOpt = None,
    delimiter: DelimiterOpt = None,
    topic: TopicOpt = None,
    current_from: CurrentFromOpt = None,
    effort_unit: EffortUnitOpt = None,
    stamp: StampOpt = None,
    # --- end of the input options ---
    # --- payload on an identified arm ---
    payload: Annotated[str | None, typer.Option(
        "--payload", help="Identify a rigid load on this LINK instead of the arm; needs --params.")] = None,
    arm_params: Annotated[Path | None, typer.Option(
        "--params", help="The arm's params.json (held fixed, its covariance propagated) for --payload.")] = None,
    drive_gains: Annotated[Literal["global", "sensor"] | None, typer.Option(
        "--drive-gains", help="Identify each joint's N·K, then the arm with them: global (these runs without the "
        "load, --loaded runs with --known-payload) or sensor (logs with a joint-torque channel, --joint-torque).")] = None,
    loaded: Annotated[list[Path] | None, typer.Option(
        "--loaded", help="Run with the known payload attached (repeatable), for --drive-gains global.")] = None,
    known_payload: Annotated[str | None, typer.Option(
        "--known-payload", help="The known load of the --loaded runs: MASS@LINK[:CX,CY,CZ] (kg, m).")] = None,
    motors_out: Annotated[Path | None, typer.Option(
        "--motors-out", help="Also write the motors YAML with the identified torque constants.")] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress lines on stderr (warnings and errors stay).")] = False,
    allow_other_robot: Annotated[bool, typer.Option(
        "--allow-other-robot", help="Fit recordings whose metadata names another robot or other motors (refused "
                                    "by default).")] = False,
    check_only: Annotated[bool, typer.Option(
        "--check-only", help="Only check what the training data can identify (informed share per base parameter, "
                             "directions the prior decides, friction not separable) and print it; no fit, nothing "
                             "written, exit 0.")] = False,
    method: Annotated[Literal["ols", "idim-iv", "didim"], typer.Option(
        "--method", help="Estimation method: ols (least squares, default), idim-iv (instrumental variables from "
                         "closed-loop simulations) or didim (Gauss-Newton on the closed-loop torque error); see "
                         "docs/methods.md.")] = "ols",
    controller_gains: Annotated[str | None, typer.Option(
        "--controller-gains", help="idim-iv/didim on logs that state no controller: KP,KD (a PD for every joint, "
                                   "N·m/rad, N·m·s/rad), JOINT=KP,KD;... or bandwidth=HZ (the built-in drives' "
                                   "PID tuned on the nominal model).")] = None,
    method_iterations: Annotated[int, typer.Option(
        "--method-iterations", help="idim-iv/didim: iterations at most; not converged by then: exit 3.")] = 20,
    method_tolerance: Annotated[float, typer.Option(
        "--method-tolerance", help="idim-iv/didim: converged when an iterate changes the predicted torque by less "
                                   "than this fraction (relative RMS).")] = 0.01,
    json_out: JsonOpt = False,
) -> None:
    """Identify inertial and friction parameters with the bounded QP of eq. 7 and write params.json."""
    import sys

    from sysid.acquisition.import_source import LogSource
    from sysid.atomic import check_output, check_outputs
    from sysid.estimation import FitOptions, FitSettings
    from sysid.estimation.delay_choice import parse_delay
    from sysid.pipeline.fit_job import motors_file_of, parse_friction_option, parse_number_or, run_fit_job
    from sysid.pipeline.method_options import MethodOptions

    warn_partials(list(datasets) + list(validate or ()))
    if check_only:  # --- a check writes nothing: no output to vet, no fit-only option ---
        from sysid.pipeline.fit_check import refuse_with_check_only

        refuse_with_check_only({"--validate": validate, "--payload": payload, "--params": arm_params,
                                "--drive-gains": drive_gains, "--loaded": loaded, "--known-payload": known_payload,
                                "--motors-out": motors_out})
    else:
        check_output(output, inputs=tuple(datasets) + tuple(validate or ()), example="params.json")
        check_outputs({"-o": output, "--motors-out": motors_out},
                      inputs=(*datasets, *(validate or ()), *(loaded or ()), Path(robot), motors, arm_params, mapping,
                              columns, Path(bounds)))
    log = log_mapping_from_cli(locals())
    method_options = MethodOptions(method, controller_gains, method_iterations, method_tolerance)
    spec = load_robot_from_cli(robot, motors, joints, lock)
    source = LogSource(spec, log, None if json_out or quiet else (lambda line: sys.stderr.write(f"sysid: {line}\n")))
    settings = FitSettings(
        options=FitOptions(solver=solver, weighting=weighting, consistency=consistency, regularization=regularization),
        prior_metric=prior_metric,
        bounds=bounds, prior=parse_number_or("--prior", prior, "auto"), friction=parse_friction_option(friction, spec.joints),
        cutoff_hz=None if cutoff == "rate" else parse_number_or("--cutoff", cutoff, "auto"), decimate=decimate,
        velocity=velocity, torque=torque_filter, workers=_workers(workers, scheduler), scheduler=scheduler,
        source=source, allow_other_robot=allow_other_robot, delay=parse_delay(delay),
        **({} if stribeck_velocity is None else {"stribeck_velocity": stribeck_velocity}),
    )
    if check_only:
        from sysid.pipeline.fit_check import run_check

        summary = run_check(spec, datasets, settings, progress=not (json_out or quiet))
        if json_out:
            print_json({k: v for k, v in summary.items() if k != "text"})
        else:
            typer.echo(summary["text"])
        return
    from sysid.progress import command_progress

    stages = command_progress("fit", quiet=json_out or quiet or sys.stderr.isatty())  # a terminal: redrawn lines
    with stages.stage("fit", f"fit {output.name} on {len(datasets)} input(s)"):
        summary = run_fit_job(spec, datasets, validate or [], settings, output,
                              motors_file=motors_file_of(robot, motors), payload=payload, arm_params=arm_params,
                              drive_gains=drive_gains, loaded=loaded or [], known_payload=known_payload,
                              motors_out=motors_out, progress=not (json_out or quiet), motors_given=motors is not None,
                              method=method_options)
    if json_out:
        # the arm fit's JSON keeps its text (as before); the payload and drive-gain summaries do not
        plain = payload is None and arm_params is None and drive_gains is None
        print_json(summary if plain else {k: v for k, v in summary.items() if k != "text"})
    else:
        typer.echo(summary["text"])
    missed = summary.get("method", {})
    if missed.get("converged") is False:  # written and shown, but a method that did not converge is no success
        sys.stderr.write(f"sysid: error: --method {missed['name']} did not converge: {missed['reason']}; params.json "
                         "holds its last iterate (raise --method-iterations, or fit with --method ols)\n")
        raise typer.Exit(GOAL_MISSED)


def _workers(text: str, scheduler: str | None) -> int:
    """``--workers`` as a process count: ``auto`` is one per usable core (1 with a remote scheduler)."""
    from sysid.errors import InputError
    from sysid.threads import resolve_workers

    if text.strip().lower() == "auto" and scheduler not in (None, "local"):
        return 1
    try:
        return resolve_workers(text)
    except ValueError:
        raise InputError(f"--workers: expected 'auto' or an integer >= 1, got {text!r}") from None


def export(
    params: Annotated[Path, typer.Argument(help="params.json written by sysid fit.")],
    fmt: Annotated[Literal["json", "yaml", "urdf", "mjcf"], typer.Option("--format", help="Output format (mjcf: MuJoCo).")] = "json",
    output: Annotated[Path | None, typer.Option("-o", "--output", help="File to write (default: beside PARAMS, "
                                                 "named for the format: params.yaml, params_identified.urdf, "
                                                 "params_identified.xml, params_export.json).")]
    = None,
    allow_inconsistent: Annotated[bool, typer.Option("--allow-inconsistent", help="urdf/mjcf: write links that are "
                                                     "not physically consistent as identified (warned).")] = False,
    merge: Annotated[Path | None, typer.Option("--merge", help="mjcf: an existing MJCF whose geometry is kept and "
                                               "whose dynamics are replaced.")] = None,
    copy_meshes: Annotated[bool, typer.Option("--copy-meshes", help="urdf/mjcf: copy the meshes into "
                                              "<output stem>_meshes/ beside the output, named relatively.")] = False,
    package_dir: PackageDirOpt = None,
    force: Annotated[bool, typer.Option("--force", help="urdf/mjcf: write the export even when MuJoCo does not "
                                        "load it.")] = False,
    json_out: JsonOpt = False,
) -> None:
    """Export identified parameters as JSON, YAML, an identified URDF or a MuJoCo MJCF."""
    from sysid.atomic import check_output
    from sysid.export import export_params

    inputs = (params,) if merge is None else (params, merge)
    output = check_output(default_export_path(params, fmt) if output is None else output, inputs=inputs,
                          example=default_export_path(params, fmt).name)
    summary = export_params(params, fmt, output, allow_inconsistent=allow_inconsistent, merge=merge,
                            copy_meshes=copy_meshes, package_dirs=tuple(package_dir or ()), force=force)
    if json_out:
        print_json(summary)
    else:
        typer.echo(f"wrote {summary['output']} ({summary['format']})")
        for line in summary.get("not_expressible", []):
            typer.echo(f"  not expressible in MuJoCo: {line}")
        for line in summary.get("dropped_lines", []):
            typer.echo(f"  DROPPED {line}")
        if summary.get("mesh_folder"):
            typer.echo(f"  copied {len(summary['copied_meshes'])} mesh(es) into {summary['mesh_folder']}")
        for load in summary.get("loads", []):
            typer.echo(f"  loads in {load['engine']}: " + ", ".join(f"{v} {k}" for k, v in load["counts"].items())
                       if load["ok"] else f"  DOES NOT LOAD in {load['engine']} (written as asked): {load['error']}")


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
    name = {"yaml": f"{params.stem}.yaml", "urdf": f"{params.stem}_identified.urdf",
            "mjcf": f"{params.stem}_identified.xml"}.get(fmt, f"{params.stem}.json")
    if name == params.name:  # never the input itself (params.json -> json, params.yaml -> yaml)
        name = f"{params.stem}_export{params.suffix}"
    return params.with_name(name)


def register(app: typer.Typer) -> None:
    """Add the fit and export commands."""
    app.command("fit")(fit)
    app.command("export")(export)
