"""`sysid replay` and `sysid scenario`."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated, Literal

import typer

from sysid_cli.common import (GOAL_MISSED, JointsOpt, JsonOpt, LockOpt, MotorsOpt, QuietOpt, RobotArg,
                              load_robot_from_cli, print_json)
from sysid_cli.scenario_command import ScenarioCommand

__all__ = ["format_figures", "register"]


_UNITS = ("deg", "s", "m", "rad", "mm", "Nm", "hz")


def _number(value: object) -> str:
    """A figure as text: floats to 4 significant digits (19.990000000000002 -> 19.99), None as '-'."""
    if value is None:
        return "-"
    if isinstance(value, bool) or not isinstance(value, float):
        return str(value)
    return f"{value:.4g}"


def format_figures(summary: dict, skip_prefix: str = "phase") -> str:
    """Human text of a summary dict: one line per figure, nested dicts and lists flattened, rounded."""
    lines = []
    for key, value in summary.items():
        if key.startswith(skip_prefix):
            continue
        stem, _, unit = key.rpartition("_")
        label = f"{stem.replace('_', ' ')} [{unit}]" if stem and unit in _UNITS else key.replace("_", " ")
        lines.append(f"{label}: {_flat(value)}")
    return "\n".join(lines)


def _flat(value: object) -> str:
    """A figure, a list or a nested dict (e.g. the clearance per link pair) as one rounded line."""
    if isinstance(value, dict):
        return ", ".join(f"{k} ({_flat(v)})" if isinstance(v, dict) else f"{k} {_flat(v)}"
                         for k, v in value.items()) or "-"
    if isinstance(value, (list, tuple)):
        return ", ".join(_flat(v) for v in value) or "none"
    return _number(value)


def replay(
    robot: RobotArg,
    log: Annotated[Path, typer.Argument(help="Recorded or imported log (.mcap).")],
    params: Annotated[Path | None, typer.Option(help="params.json from sysid fit (the observer's model).")] = None,
    output: Annotated[Path | None, typer.Option("-o", "--output", help="Write the log with /estimate/tau_ext.")] = None,
    gain: Annotated[float, typer.Option(help="Observer gain L [1/s] for every joint.")] = 50.0,
    model: Annotated[Literal["params", "nominal"] | None, typer.Option(help="Observer model: params (default with --params) or nominal "
                                                   "(the URDF's).")] = None,
    nominal: Annotated[bool, typer.Option("--nominal", hidden=True, help="Old spelling of --model nominal.")] = False,
    motors: MotorsOpt = None,
    joints: JointsOpt = None,
    lock: LockOpt = None,
    quiet: QuietOpt = False,
    json_out: JsonOpt = False,
) -> None:
    """Replay the momentum observer (eq. 11-16) over a log: residual on free motion, tracking of known torque."""
    from sysid.atomic import check_output
    from sysid.validation import run_replay

    if output is not None:
        check_output(output, inputs=(log, params, motors, Path(robot)), example="replay.mcap")
    from sysid.errors import InputError

    if nominal and model not in (None, "nominal"):
        raise InputError(f"--nominal and --model {model} contradict each other; give --model nominal or params")
    chosen = "nominal" if nominal else model
    if chosen not in (None, "params", "nominal"):
        raise InputError(f"--model {chosen!r}: a replay's observer model is params or nominal (truth exists only "
                         "for simulated scenarios)")
    spec = load_robot_from_cli(robot, motors, joints, lock)
    from sysid.progress import command_progress

    with command_progress("replay", quiet=quiet or json_out).stage("replay", f"replay the observer over {log.name}"):
        summary = run_replay(spec, log, params, output, gain, chosen == "nominal", motors_given=motors is not None)
    if json_out:
        print_json(summary)
        return
    typer.echo(f"replay {log.name} with {summary['model']}: residual RMS {summary['residual_rms']:.4f} N·m")
    if "tracking_rmse" in summary:
        typer.echo(f"  tracking RMSE {summary['tracking_rmse']:.4f} N·m, delay {summary['delay_s'] * 1000:.0f} ms")
    if output is not None:
        typer.echo(f"wrote {output}")


def scenario(
    ctx: typer.Context,
    name: Annotated[str, typer.Argument(help="The scenario (the registry's names).")],
    robot: Annotated[str | None, typer.Argument(help="Bundled robot (default: the demo robot, see `sysid models`).",
                                                show_default=False)] = None,
    params: Annotated[Path | None, typer.Option(help="params.json from sysid fit (the observer's model).")] = None,
    model: Annotated[Literal["params", "nominal", "truth"] | None, typer.Option(help="Observer model: params (default with --params), nominal or "
                                                   "truth (the simulated robot's own).")] = None,
    output: Annotated[Path | None, typer.Option("-o", "--output", help="Write the run as MCAP.")] = None,
    gain: Annotated[float, typer.Option(help="Observer gain L [1/s].")] = 50.0,
    duration: Annotated[float | None, typer.Option(help="Run time in seconds (default: the scenario's).")] = None,
    seed: Annotated[int, typer.Option(help="Measurement-noise seed.")] = 0,
    force: Annotated[bool, typer.Option("--force", help="Write the run even if the arms collide.")] = False,
    quiet: QuietOpt = False,
    json_out: JsonOpt = False,
) -> None:
    """Simulate an interaction scenario of the registry (listed below) with the observer and the admittance.

    Exit code 3 when the run misses its goal (its figures are printed and the file is written first).
    """
    from sysid.atomic import check_output
    from sysid.model.registry import DEMO_ROBOT
    from sysid.scenarios import ScenarioSpec, run_scenario_command
    from sysid_cli.scenario_command import OPTIONS_KEY

    if output is not None:
        check_output(output, inputs=(params, Path(robot) if robot else None), example=f"{name}.mcap")
    spec = ScenarioSpec(name=name, robot=robot or DEMO_ROBOT, model=model or "params", params=str(params) if params else None,
                        observer_gain=gain, duration=duration, seed=seed, options=ctx.meta.get(OPTIONS_KEY, {}))
    from sysid.progress import command_progress

    with command_progress("scenario", quiet=quiet or json_out).stage("scenario", f"simulate scenario {name}"):
        summary = run_scenario_command(spec, output, force=force)
    if json_out:
        print_json(summary)
    else:
        typer.echo(format_figures({k: v for k, v in summary.items() if k != "goal"}))
    goal = summary.get("goal")
    if goal is not None and not goal["met"]:  # a run that missed its goal is never reported as success
        sys.stderr.write(f"sysid: error: scenario {name} missed its goal: {goal['what']} {goal['value']:.4g}, "
                         f"wanted {goal['sense']} {goal['limit']:g} ({goal['why']})\n")
        raise typer.Exit(GOAL_MISSED)
    if goal is not None and not json_out:
        typer.echo(f"goal met: {goal['what']} {goal['value']:.4g} {goal['sense']} {goal['limit']:g}")


def register(app: typer.Typer) -> None:
    """Add the runtime commands."""
    app.command("replay")(replay)
    app.command("scenario", cls=ScenarioCommand)(scenario)
