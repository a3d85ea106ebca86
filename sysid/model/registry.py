"""One entry point for robots: a bundled name or a URDF path, plus joint selection.

``load_robot("ever6")`` gives the bundled robot with its default identified joints;
``load_robot("arm.urdf", motors="motors.yaml", joints=[...], locked={...})`` any URDF.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from pathlib import Path

from sysid.errors import FileFormatError, InputError, UnknownRobotError
from sysid.model.bundled import BUNDLED, get_bundled
from sysid.model.robot import RobotSpec, robot_from_urdf

__all__ = ["load_robot", "parse_joint_list", "parse_locks"]


def parse_joint_list(text: str | None) -> list[str] | None:
    """``"a,b,c"`` -> ``["a", "b", "c"]``; None or ``""`` -> None; ``"all"`` -> ``[]`` (every joint)."""
    if text is None or not text.strip():
        return None
    if text.strip() == "all":
        return []
    return [part.strip() for part in text.split(",") if part.strip()]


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
