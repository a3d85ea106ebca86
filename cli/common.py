"""What every command shares: robot options, JSON output, error reporting.

Commands stay thin: parse, call one library function, print. Any
:class:`sysid.errors.SysidError` becomes one line on stderr and exit code 2 (see
:func:`sysid_cli.app.main`).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated, Any

import typer

__all__ = ["GOAL_MISSED", "STOP", "CollisionOpt", "PackageDirOpt", "RobotArg", "MotorsOpt", "JointsOpt", "LockOpt",
           "JsonOpt", "QuietOpt", "load_robot_from_cli", "print_json", "fail", "stop_code"]

# Exit code of a command that ran but whose result misses its own goal (a reach that never
# settled, ...): its figures are printed, then one error line; 2 stays bad input, 1 a bug.
GOAL_MISSED = 3

#: The signal that stopped the running command (set by the CLI's handler), and whether the
#: command already printed its own line about it.
STOP: dict[str, int | bool | None] = {"signal": None, "said": False}


def stop_code() -> int:
    """The exit code of a command stopped by a signal: 143 for SIGTERM, else 130 (Ctrl-C)."""
    import signal

    return 128 + int(STOP["signal"]) if STOP["signal"] == signal.SIGTERM else 130


RobotArg = Annotated[str, typer.Argument(help="Bundled robot name (see `sysid models`) or path to a URDF file.")]
MotorsOpt = Annotated[
    Path | None,
    typer.Option("--motors", help="Motors YAML (gear ratio, torque constant, rotor inertia, current limit, limits)."),
]
JointsOpt = Annotated[
    str | None,
    typer.Option("--joints", help="Comma-separated identified joints, or 'all'. Default: the robot's default set."),
]
LockOpt = Annotated[
    list[str] | None,
    typer.Option("--lock", help="Lock a non-identified joint: NAME=DEGREES (repeatable)."),
]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print one JSON object on stdout instead of text.")]
QuietOpt = Annotated[bool, typer.Option(
    "--quiet", "-q", help="No progress lines on stderr (warnings and errors stay).")]
CollisionOpt = Annotated[
    Path | None,
    typer.Option("--collision", help="Collision YAML (links: {LINK: [shapes]}, allow, mode: replace|extend) "
                                     "replacing or extending the robot's own collision geometry."),
]
PackageDirOpt = Annotated[
    list[Path] | None,
    typer.Option("--package-dir", help="Folder holding the ROS packages that package:// mesh URIs name "
                                       "(repeatable; searched before ROS_PACKAGE_PATH)."),
]


def load_robot_from_cli(robot: str, motors: Path | None, joints: str | None, lock: list[str] | None):
    """The :class:`sysid.model.RobotSpec` the robot options describe."""
    from sysid.model import load_robot, parse_joint_list, parse_locks

    return load_robot(robot, motors=motors, joints=parse_joint_list(joints), locked=parse_locks(lock))


def print_json(obj: Any) -> None:
    """One JSON object on stdout (non-finite numbers become null)."""
    from sysid.jsonable import to_jsonable

    sys.stdout.write(json.dumps(to_jsonable(obj), indent=2) + "\n")


def fail(message: str) -> None:
    """Report one line on stderr and exit with code 2."""
    sys.stderr.write(f"sysid: error: {message}\n")
    raise SystemExit(2)
