"""`sysid excite`: a safe excitation trajectory (paper, optimized or random preset) to CSV + JSON."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from sysid_cli.common import JointsOpt, JsonOpt, LockOpt, MotorsOpt, RobotArg, load_robot_from_cli, print_json

__all__ = ["register"]


def excite(
    robot: RobotArg,
    output: Annotated[Path, typer.Option("-o", "--output",
                                         help="Trajectory CSV (SI); traj.json is written beside it.")],
    preset: Annotated[str, typer.Option(help="paper (EveR6 Tables 1-2, ever6 joints 1/2/4), optimized, or random.")]
    = "paper",
    periods: Annotated[int, typer.Option(help="Whole periods of the Fourier series between the rest windows.")] = 5,
    rate: Annotated[float, typer.Option(help="Sample rate in Hz; 100 = the paper's 10 ms loop.")] = 100.0,
    harmonics: Annotated[int | None, typer.Option(help="Number of harmonics N (default 5, the paper's).")] = None,
    omega_f: Annotated[float | None, typer.Option(
        "--omega-f", help="Fundamental frequency in rad/s (default 1.57, the paper's).")]
    = None,
    window: Annotated[float | None, typer.Option(help="Rest-to-series blend duration in s (default half a period).")]
    = None,
    seed: Annotated[int, typer.Option(help="Seed of the random preset and of the optimiser's random start.")] = 0,
    time_limit: Annotated[float, typer.Option(
        "--time-limit", help="Wall-time safety limit in s of the optimized preset, set-up included: cuts the "
                             "optimisation short with a warning (the result then depends on the machine).")]
    = 60.0,
    max_iter: Annotated[int | None, typer.Option(
        "--max-iter", help="Optimizer iterations of the optimized preset (default 500); with the tolerance, "
                           "the stopping rule: the same design on every machine.")] = None,
    force: Annotated[bool, typer.Option("--force", help="Write even a trajectory that violates a limit.")] = False,
    plot: Annotated[Path | None, typer.Option(help="Also draw position/velocity/acceleration per joint to this PNG.")]
    = None,
    motors: MotorsOpt = None,
    joints: JointsOpt = None,
    lock: LockOpt = None,
    json_out: JsonOpt = False,
) -> None:
    """Design an excitation trajectory that starts and ends at rest within the robot's limits."""
    from sysid.errors import LimitViolationError
    from sysid.excitation import excite as run_excite
    from sysid.excitation import format_summary

    from sysid.atomic import check_output

    check_output(output, example="traj.csv")
    check_output(output.with_suffix(".json"))
    if plot is not None:
        check_output(plot, option="--plot", example="traj.png")
    spec = load_robot_from_cli(robot, motors, joints, lock)
    if preset == "optimized":
        sys.stderr.write(f"sysid: optimizing the excitation (time limit {time_limit:g} s)...\n")
    try:
        result = run_excite(spec, output, preset, periods=periods, rate=rate, harmonics=harmonics, omega_f=omega_f,
                            window_s=window, seed=seed, time_limit_s=time_limit, max_iter=max_iter, force=force,
                            plot=plot)
    except LimitViolationError as exc:  # one line per violation, then the error line (exit 2)
        for line in getattr(exc, "violations", ()):
            sys.stderr.write(f"sysid: warning: limit violation: {line}\n")
        raise
    for line in result.limits.lines():  # only reached with --force
        sys.stderr.write(f"sysid: warning: written despite {line}\n")
    if json_out:
        print_json({**result.summary(), "output": str(output), "json": str(output.with_suffix(".json")),
                    "plot": None if plot is None else str(plot)})
        return
    typer.echo(format_summary(result))
    typer.echo(f"wrote {output} and {output.with_suffix('.json')}" + (f" and {plot}" if plot else ""))


def register(app: typer.Typer) -> None:
    """Add the excitation command to the app."""
    app.command("excite")(excite)
