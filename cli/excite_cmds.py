"""`sysid excite`: a safe excitation trajectory (paper, optimized or random preset) to CSV + JSON."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated, Literal

import typer

from sysid_cli.common import (GOAL_MISSED, CollisionOpt, JointsOpt, JsonOpt, LockOpt, MotorsOpt, PackageDirOpt,
                              RobotArg, load_robot_from_cli, print_json)

__all__ = ["register"]


def excite(
    robot: RobotArg,
    output: Annotated[Path, typer.Option("-o", "--output",
                                         help="Trajectory CSV (SI); traj.json is written beside it (an existing "
                                              "traj.json that is not a trajectory sidecar is never replaced: refused).")],
    preset: Annotated[Literal["paper", "optimized", "random"] | None, typer.Option(
        help="paper (EveR6 Tables 1-2, for robots whose registry entry lists it), optimized, or random. Default: "
             "paper where the registry lists it, else optimized.")]
    = None,
    periods: Annotated[int | None, typer.Option(
        help="Whole periods of the Fourier series between the rest windows (default 5; 2 with --payload).")] = None,
    rate: Annotated[float, typer.Option(help="Sample rate in Hz; 100 = the paper's 10 ms loop.")] = 100.0,
    harmonics: Annotated[int | None, typer.Option(help="Number of harmonics N (default 5, the paper's).")] = None,
    omega_f: Annotated[float | None, typer.Option(
        "--omega-f", help="Fundamental frequency in rad/s (default 1.57, the paper's).")]
    = None,
    window: Annotated[float | None, typer.Option(help="Rest-to-series blend duration in s (default half a period).")]
    = None,
    seed: Annotated[int, typer.Option(help="Seed of the random preset and of the optimiser's random start.")] = 0,
    time_limit: Annotated[float, typer.Option(
        "--time-limit", help="Wall-time safety cap in s of the optimized preset, set-up included: only cuts the "
                             "optimisation short, with a warning (the result then depends on the machine).")]
    = 60.0,
    max_iter: Annotated[int | None, typer.Option(
        "--max-iter", help="Optimizer iterations per start and stage of the optimized preset (default 60 up to 6 "
                           "joints, 360/joints beyond, at least 15; the polish takes at most 30): the stopping rule, "
                           "the same design on every machine.")] = None,
    starts: Annotated[int | None, typer.Option(
        "--starts", help="Starting points of the optimized preset (default 2): the paper preset (or the random "
                         "one), then seeded blends of it with random series; the best result is kept.")] = None,
    workers: Annotated[int | None, typer.Option(
        "--workers", help="Processes for the starts (default: the usable cores); the design does not depend on it.")]
    = None,
    force: Annotated[bool, typer.Option("--force", help="Write even a trajectory that violates a limit.")] = False,
    plot: Annotated[Path | None, typer.Option(help="Also draw position/velocity/acceleration per joint to this PNG.")]
    = None,
    clearance: Annotated[float, typer.Option(
        "--clearance", help="Clearance in m the optimized preset keeps between links and to the environment, "
                            "and the threshold every preset's result is checked against (exit 3 when missed).")]
    = 0.03,
    environment: Annotated[Path | None, typer.Option(
        "--environment", help="YAML of environment shapes (table plane, boxes) checked against the links.")]
    = None,
    collision: CollisionOpt = None,
    package_dir: PackageDirOpt = None,
    motors: MotorsOpt = None,
    joints: JointsOpt = None,
    lock: LockOpt = None,
    # --- a short wrist excitation for a payload ---
    payload: Annotated[str | None, typer.Option(
        "--payload", help="Design the short excitation of a load on this LINK: only the last three joints of its "
        "chain move, the candidate with the best-conditioned payload columns is kept (--periods default 2).")]
    = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress lines on stderr (warnings and errors stay).")] = False,
    fmt: Annotated[Literal["csv", "ros2"], typer.Option(
        "--format", help="csv (traj.csv + traj.json), or ros2: also a FollowJointTrajectory goal (STEM.goal.yaml "
        "for ros2 action send_goal), a JointTrajectory MCAP (STEM.ros2.mcap) and a joint_trajectory_controller "
        "snippet (STEM.controller.yaml).")] = "csv",
    json_out: JsonOpt = False,
) -> None:
    """Design an excitation trajectory that starts and ends at rest within the robot's limits."""
    from sysid.errors import LimitViolationError
    from sysid.excitation import excite as run_excite
    from sysid.excitation import format_summary

    from sysid.atomic import check_output, check_outputs, check_sidecar

    check_output(output, example="traj.csv")
    inputs = (Path(robot), motors, environment)
    ros2_outputs = {f"--format ros2 {suffix}": output.with_name(output.with_suffix("").name + suffix)
                    for suffix in ((".goal.yaml", ".ros2.mcap", ".controller.yaml") if fmt == "ros2" else ())}
    check_outputs({"-o": output, f"-o {output.name}'s sidecar": output.with_suffix(".json"), "--plot": plot,
                   **ros2_outputs}, inputs=inputs)
    check_sidecar(output.with_suffix(".json"), "sysid.trajectory/1", written_for=f"-o {output}")
    spec = load_robot_from_cli(robot, motors, joints, lock)
    if payload is not None and fmt == "ros2":
        from sysid.errors import InputError

        raise InputError("--format ros2 writes a whole excitation; design the payload run as csv (no --format)")
    if payload is not None:
        from sysid.excitation.payload_excitation import excite_payload

        design = excite_payload(spec, payload, output, periods=2 if periods is None else periods, rate=rate,
                                harmonics=harmonics, omega_f=omega_f, window_s=window, seed=seed, force=force)
        if json_out:
            print_json({**design.summary(), "output": str(output), "json": str(output.with_suffix(".json"))})
            return
        typer.echo(format_summary(design.result))
        typer.echo(f"payload {payload}: moving {', '.join(design.moving)}; condition number of its 10 columns "
                   f"{design.condition_number:.2f}")
        typer.echo(f"wrote {output} and {output.with_suffix('.json')}")
        return
    periods = 5 if periods is None else periods
    if preset is None:
        from sysid.excitation.presets import default_preset

        preset = default_preset(spec)
    from sysid.progress import command_progress

    # the other presets take < 1 s; --json keeps stdout one object and its stage line on stderr
    stages = command_progress("excite", quiet=quiet or preset != "optimized")
    try:
        with stages.stage("excite", f"optimize the excitation (time limit {time_limit:g} s)"):
            result = run_excite(spec, output, preset, periods=periods, rate=rate, harmonics=harmonics, omega_f=omega_f,
                                window_s=window, seed=seed, time_limit_s=time_limit, max_iter=max_iter,
                                starts=starts, workers=workers, force=force, plot=plot, clearance=clearance,
                                environment=environment, collision=collision, package_dirs=tuple(package_dir or ()))
    except LimitViolationError as exc:  # one line per violation, then the error line (exit 2)
        for line in getattr(exc, "violations", ()):
            sys.stderr.write(f"sysid: warning: {getattr(exc, 'kind', 'limit violation')}: {line}\n")
        raise
    for line in result.limits.lines():  # only reached with --force
        sys.stderr.write(f"sysid: warning: written despite {line}\n")
    for v in result.clearance.violations if result.clearance is not None else ():
        if v.distance < 0:  # contact: only written with --force (a clearance missed is the exit-3 line below)
            sys.stderr.write(f"sysid: warning: written despite collision {v.line()}\n")
    c = result.clearance
    for line in c.unchecked if c is not None else ():
        sys.stderr.write(f"sysid: warning: clearance: not checked: {line}\n")
    ros2 = _write_ros2(output) if fmt == "ros2" else None
    if json_out:
        print_json({**result.summary(), "output": str(output), "json": str(output.with_suffix(".json")),
                    "plot": None if plot is None else str(plot),
                    **({"ros2": {"goal": str(ros2.goal), "mcap": str(ros2.mcap), "controller": str(ros2.controller),
                                 "goal_points": ros2.goal_points, "goal_stride": ros2.goal_stride}} if ros2 else {})})
    else:
        typer.echo(format_summary(result))
        typer.echo(f"wrote {output} and {output.with_suffix('.json')}" + (f" and {plot}" if plot else ""))
        if ros2 is not None:
            kept = "every knot" if ros2.goal_stride == 1 else f"one knot in {ros2.goal_stride}"
            typer.echo(f"wrote {ros2.goal} ({ros2.goal_points} points, {kept}), {ros2.mcap} (every knot) and "
                       f"{ros2.controller}")
    if c is not None and c.status == "missed":  # written (no contact), but closer than asked: the goal is missed
        fix = ("use --preset optimized (it keeps --clearance) or lower --clearance" if result.preset == "paper" else
               "lower --clearance (a pair the robot's structure holds closer cannot keep it), or try more --starts "
               "or another --seed")
        sys.stderr.write(f"sysid: error: the trajectory misses its clearance: min {1000 * c.min_clearance:.1f} mm "
                         f"against {1000 * c.threshold:.0f} mm required ({c.violations[0].line()}); written, but "
                         f"do not run it as a {1000 * c.threshold:.0f} mm design; {fix}\n")
        raise typer.Exit(GOAL_MISSED)


def _write_ros2(output: Path):
    """The ROS 2 files of the trajectory just written (read back from its CSV)."""
    from sysid.dataset.ros2_trajectory import write_ros2_trajectory
    from sysid.model.trajectory import as_trajectory

    traj = as_trajectory(output)
    return write_ros2_trajectory(output.with_suffix(""), traj.joints, traj.t, traj.q, traj.dq, traj.ddq)


def register(app: typer.Typer) -> None:
    """Add the excitation command to the app."""
    app.command("excite")(excite)
