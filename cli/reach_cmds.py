"""`sysid reach`: seed 001's reaching task on the simulated robot, with or without gravity compensation."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated, Literal

import typer

from sysid_cli.common import GOAL_MISSED, CollisionOpt, JsonOpt, MotorsOpt, QuietOpt, RobotArg, print_json

__all__ = ["register", "format_reach"]


def _start_angles(items: list[str] | None) -> dict[str, float]:
    from sysid.errors import InputError

    out: dict[str, float] = {}
    for item in items or ():
        name, sep, value = item.partition("=")
        try:
            if not sep or not name.strip():
                raise ValueError
            out[name.strip()] = float(value)
        except ValueError:
            raise InputError(f"--start {item!r}: expected JOINT=DEGREES, e.g. --start joint4=-45") from None
    return out


def format_reach(summary: dict) -> str:
    """Human text of a reach summary (the dict of :meth:`sysid.pipeline.reach_run.ReachResult.summary`)."""
    target = ", ".join(f"{v:.3f}" for v in summary["target"])
    settle = summary["settling_time_s"]
    band = 1e3 * summary["settle_tolerance_m"]
    settled = f"{settle:.3f} s ({band:g} mm band)" if settle is not None else f"not settled ({band:g} mm band)"
    tuning = summary["pid_tuning"]
    pid = "explicit gains" if tuning is None else f"{tuning['bandwidth_hz']:g} Hz, T_i {tuning['integral_time_s']:g} s"
    return "\n".join([
        f"reach {summary['robot']}: {summary['arm']} arm to ({target}) m, gravity compensation: {summary['gravity']}",
        f"  plan {summary['plan']}: move {summary['tmove_s']:g} s, run {summary['duration_s']:.3f} s at "
        f"{1e3 * summary['control_period_s']:g} ms; PID {pid}",
        f"  final error {1e3 * summary['final_error_m']:.3f} mm, settling time {settled}",
        f"  peak joint velocity {summary['peak_joint_velocity']:.3f} rad/s, output saturated: "
        f"{'yes (' + str(summary['saturated_ticks']) + ' ticks)' if summary['saturated'] else 'no'}",
        "  goal: " + ("met" if summary["goal_met"] else f"MISSED ({len(summary['failures'])} failure(s))"),
    ])


def reach(
    robot: RobotArg,
    target: Annotated[tuple[float, float, float], typer.Option(
        "--target", help="Tool target X Y Z in metres, global base frame (x forward, y left, z up; origin at the right "
                         "arm's frame 0).")],
    arm: Annotated[Literal["right", "left"], typer.Option(help="The arm that reaches.")] = "right",
    params: Annotated[Path | None, typer.Option(
        "--params", help="params.json from `sysid fit`: gravity compensation from the identified parameters.")] = None,
    nominal_gravity: Annotated[bool, typer.Option(
        "--nominal-gravity", help="Gravity compensation from the nominal model (no params file).")] = False,
    tmove: Annotated[float, typer.Option("--tmove", help="Duration of the minimum-jerk move, s.")] = 2.0,
    hold: Annotated[float, typer.Option("--hold", help="Run time after the move, s.")] = 3.0,
    period_ms: Annotated[float, typer.Option("--period-ms", help="Control period, ms; 8 = the report's.")] = 8.0,
    plan: Annotated[Literal["cartesian", "joint"], typer.Option(
        help="cartesian (straight minimum-jerk path + differential IK, the report's) or joint (IK once, "
             "minimum jerk per joint).")] = "cartesian",
    start: Annotated[list[str] | None, typer.Option(
        "--start", help="Start angle JOINT=DEGREES (repeatable); default: arms hanging, elbows bent 30 deg.")] = None,
    bandwidth: Annotated[float | None, typer.Option(help="PID tuning: PD bandwidth, Hz (default 5).")] = None,
    integral_time: Annotated[float | None, typer.Option(
        "--integral-time", help="PID tuning: integral time constant, s (default 2).")] = None,
    settle_mm: Annotated[float, typer.Option("--settle-mm", help="Band of the settling time, mm.")] = 1.0,
    truth_seed: Annotated[int | None, typer.Option(
        "--truth-seed", help="Seed of the true robot (default: sysid record's, so fits of its recordings apply).")]
    = None,
    seed: Annotated[int, typer.Option(help="Seed of the measurement noise.")] = 0,
    motors: MotorsOpt = None,
    collision: CollisionOpt = None,
    quiet: QuietOpt = False,
    json_out: JsonOpt = False,
) -> None:
    """Reach a target with one arm in simulation: minimum-jerk plan, joint PID at 8 ms, gravity compensation."""
    from sysid.acquisition.truth import DEFAULT_TRUTH_SEED
    from sysid.pipeline.reach_run import ReachSpec
    from sysid.pipeline.reach_run import reach as run
    from sysid.runtime import DEFAULT_BANDWIDTH_HZ, DEFAULT_INTEGRAL_TIME_S

    spec = ReachSpec(
        arm=arm, target=target, tmove_s=tmove, hold_s=hold, dt=period_ms / 1e3, plan=plan,
        start_deg=_start_angles(start), settle_tolerance_m=settle_mm / 1e3,
        bandwidth_hz=DEFAULT_BANDWIDTH_HZ if bandwidth is None else bandwidth,
        integral_time_s=DEFAULT_INTEGRAL_TIME_S if integral_time is None else integral_time,
        truth_seed=DEFAULT_TRUTH_SEED if truth_seed is None else truth_seed, seed=seed,
        collision=None if collision is None else str(collision),
    )
    from sysid.progress import command_progress

    with command_progress("reach", quiet=quiet or json_out).stage("reach", f"simulate the {arm} arm's reach"):
        result = run(robot, spec, params=params, nominal_gravity=nominal_gravity, motors=motors)
    summary = result.summary()
    summary["params"] = None if params is None else str(params)
    if json_out:
        print_json(summary)
    else:
        typer.echo(format_reach(summary))
    if summary["failures"]:  # a reach that missed its goal is never reported as success
        for line in summary["failures"][1:]:
            sys.stderr.write(f"sysid: warning: {line}\n")
        sys.stderr.write(f"sysid: error: reach missed its goal: {summary['failures'][0]}\n")
        raise typer.Exit(GOAL_MISSED)


def register(app: typer.Typer) -> None:
    """Add the reach command to the app."""
    app.command("reach")(reach)

