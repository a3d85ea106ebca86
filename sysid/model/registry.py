"""One entry point for robots: a bundled name or a URDF path, plus joint selection; and the
questions the stages ask the registry instead of comparing robot names.

``load_robot("ever6")`` gives the bundled robot with its default identified joints;
``load_robot("arm.urdf", motors="motors.yaml", joints=[...], locked={...})`` any URDF.
:func:`register_robot` adds an entry at run time (a third robot, with no edit elsewhere).
:data:`DEMO_ROBOT` is the entry flagged ``demo``; :func:`robot_entry`, :func:`scenario_arms`
and :func:`dh_arm_tables` answer what the excitation presets, the interaction scenarios and
the kinematics need to know about a robot.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from pathlib import Path

import yaml

from sysid import yaml12
from sysid.errors import FileFormatError, InputError, UnknownRobotError
from sysid.model.bundled import BUNDLED, BundledRobot, PaperArm, get_bundled, robot_dir
from sysid.model.robot import RobotSpec, robot_from_urdf

__all__ = [
    "DEMO_ROBOT", "dh_arm_tables", "load_robot", "parse_joint_list", "parse_locks", "register_robot", "robot_entry",
    "scenario_arms", "unregister_robot",
]

#: The robot ``sysid demo``, the interaction scenarios and the benchmarks run on: the entry flagged ``demo``.
DEMO_ROBOT: str = next(name for name, entry in BUNDLED.items() if entry.demo)


def register_robot(entry: BundledRobot, *, replace: bool = False) -> BundledRobot:
    """Add a robot to the registry at run time: :func:`load_robot` and every command then know it.

    Raises:
        InputError: the name is taken (pass ``replace=True`` to replace it).
    """
    if entry.name in BUNDLED and not replace:
        raise InputError(f"robot {entry.name!r} is already registered; choose another name or pass replace=True")
    BUNDLED[entry.name] = entry
    return entry


def unregister_robot(name: str) -> None:
    """Remove a robot added with :func:`register_robot` (unknown names are ignored)."""
    BUNDLED.pop(name, None)


def robot_entry(name: str) -> BundledRobot | None:
    """The registry entry of a robot name, or None (a URDF loaded from a path has none)."""
    return BUNDLED.get(name)


def scenario_arms(robot: str, scenario: str) -> tuple[PaperArm, ...]:
    """The arms an interaction scenario uses on a robot, in the order the scenario lists them.

    Raises:
        InputError: the robot's registry entry does not say which arms play the scenario.
    """
    entry = robot_entry(robot)
    names = entry.scenario_arms.get(scenario) if entry is not None else None
    if not names:
        able = sorted(n for n, e in BUNDLED.items() if scenario in e.scenario_arms)
        why = ("it has no registry entry (a URDF given by path has none)" if entry is None
               else "its registry entry lists no arms for it")
        raise InputError(f"scenario {scenario} has no joint assignment for robot {robot!r}: {why}; scenarios need a "
                         "robot whose registry entry maps the EveR6 paper's arm joints (paper_arms and scenario_arms "
                         f"of sysid.model.registry.register_robot); it runs on {able}")
    return tuple(entry.paper_arms[a] for a in names)


def dh_arm_tables(robot: str | None = None) -> tuple[str, dict]:
    """The DH arm tables of a robot: ``(name, parsed YAML)``; None picks the first entry that has them.

    The entry's ``dh_tables`` is a file in the robot's bundled folder, or an absolute path (a
    robot registered at run time).

    Raises:
        InputError: the robot has no DH arm tables.
    """
    with_tables = sorted(n for n, e in BUNDLED.items() if e.dh_tables)
    name = robot if robot is not None else (with_tables[0] if with_tables else "")
    entry = robot_entry(name)
    if entry is None or not entry.dh_tables:
        raise InputError(f"robot {name!r} has no DH arm tables; kinematics and reach support {with_tables}")
    path = Path(entry.dh_tables) if Path(entry.dh_tables).is_absolute() else robot_dir(name) / entry.dh_tables
    return name, yaml12.safe_load(path.read_text(encoding="utf-8"))


def parse_joint_list(text: str | None) -> list[str] | None:
    """``"a,b,c"`` -> ``["a", "b", "c"]``; None (no ``--joints``) -> None (the default set);
    ``"all"`` -> ``[]`` (every joint).

    Raises:
        InputError: the text names no joint (``""``, ``","``, blanks) or leaves a name empty
            (``"a,,b"``): one refusal for each, never a silent choice between "all" and "default".
    """
    if text is None:
        return None
    if text.strip() == "all":
        return []
    parts = [part.strip() for part in text.split(",")]
    if not any(parts) or not all(parts):
        what = "names no joint" if not any(parts) else "has an empty name between commas"
        raise InputError(f"--joints {text[:60]!r}: {what}; give comma-separated joint names, 'all', or leave the "
                         "flag out for the robot's default set")
    return parts


def parse_locks(items: Iterable[str] | None) -> dict[str, float]:
    """``["joint3=-50", ...]`` (degrees) -> ``{"joint3": radians}``.

    Raises:
        InputError: an item is not ``NAME=DEGREES``.
    """
    locks: dict[str, float] = {}
    for item in items or ():
        name, sep, value = item.partition("=")
        try:
            if not sep or not name.strip():
                raise ValueError
            locks[name.strip()] = math.radians(float(value))
        except ValueError:
            raise InputError(f"--lock {item!r}: expected NAME=DEGREES, e.g. --lock r_joint3=-50") from None
    return locks


def load_robot(
    robot: str | Path,
    motors: str | Path | None = None,
    joints: Iterable[str] | None = None,
    locked: Mapping[str, float] | None = None,
) -> RobotSpec:
    """Load a bundled robot by name or a URDF file by path.

    Args:
        robot: bundled name (see ``sysid models``) or path of a ``.urdf`` file.
        motors: motors YAML (gear ratios, torque constants, friction, limits). For a URDF it is
            needed to convert current to torque; for a bundled robot it replaces the bundled one.
        joints: identified joints; None keeps the robot's default, an empty list means all.
        locked: lock angles [rad] of joints not identified.
    """
    text = str(robot)
    is_path = text.endswith(".urdf") or "/" in text or Path(text).is_file()
    if not is_path:
        entry = get_bundled(text)
        spec = entry.load(tuple(joints) if joints is not None else None)
        if motors is not None:
            spec = robot_from_urdf(spec.urdf, motors, joints=spec.joints, name=spec.name, source=spec.source)
        return spec.select(locked=locked) if locked else spec
    if not Path(text).exists():
        if text in BUNDLED:
            raise UnknownRobotError(f"{text!r} is not a file")
        raise FileFormatError(f"{text}: URDF file not found; give an existing .urdf path or a bundled name ({list(BUNDLED)})")
    return robot_from_urdf(text, motors, joints=joints, locked=locked)
