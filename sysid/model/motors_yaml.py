"""Reading a motors YAML: the per-joint drive data that a URDF does not hold.

Format (SI units unless a key says otherwise)::

    defaults:                 # optional, merged under every joint entry
      gear_ratio: 100
    joints:
      r_joint1:
        gear_ratio: 100           # N, motor turns per joint turn
        torque_constant: 0.0369   # K [N·m/A]
        rotor_inertia: 1.8e-5     # motor side [kg·m²]
        current_limit: 8.18       # [A]
        friction: {viscous: 0.8, coulomb: 1.0, offset: 0.0}   # nominal, optional
        limits:                   # optional; override or complete the URDF's limits
          lower_deg: -30          # or lower: [rad]
          upper_deg: 80           # or upper: [rad]
          velocity: 4.29          # [rad/s]
          acceleration: 15.0      # [rad/s²]  (URDF has none; inf when absent)
          torque: 30.2            # [N·m]; the smaller of this, the URDF effort and N·K·I_max wins
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import yaml

from sysid import yaml12
from sysid.errors import MotorSpecError
from sysid.model.drives import FrictionSpec, JointLimits, MotorSpec
from sysid.model.urdf import UrdfJoint
from sysid.paths import read_input_text

__all__ = ["JointDrive", "load_motors", "parse_motors"]

_MOTOR_KEYS = {"gear_ratio", "torque_constant", "rotor_inertia", "current_limit", "friction", "limits"}
_LIMIT_KEYS = {"lower", "upper", "lower_deg", "upper_deg", "velocity", "acceleration", "torque"}
_FRICTION_KEYS = {f.name for f in fields(FrictionSpec)}  # the friction table's motors_key values


@dataclass(frozen=True)
class JointDrive:
    """Everything sysid knows about one movable joint beyond its kinematics.

    Attributes:
        motor: the motor and gear, or None when the file gives none for this joint.
        friction: nominal friction (zeros when the file gives none).
        limits: position, velocity, acceleration and torque limits.
    """

    motor: MotorSpec | None
    friction: FrictionSpec
    limits: JointLimits


def load_motors(path: str | Path, joints: Iterable[UrdfJoint]) -> dict[str, JointDrive]:
    """Read a motors YAML file and combine it with the URDF's limits.

    Args:
        path: the YAML file.
        joints: the movable joints of the robot, with their URDF limits.

    Returns:
        One :class:`JointDrive` per movable joint, keyed by joint name.

    Raises:
        MotorSpecError: missing file, YAML syntax error, unknown joint or key, non-physical value.
    """
    path = Path(path)
    if not path.is_file():
        raise MotorSpecError(f"{path}: motors file not found; give --motors PATH to an existing YAML file")
    text = read_input_text(path, what="motors file", error=MotorSpecError)  # a regular file within the size limit
    try:
        data = yaml12.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = f" at line {mark.line + 1}" if mark is not None else ""
        raise MotorSpecError(f"{path}: invalid YAML{line}; fix the syntax of the motors file") from None
    return parse_motors(data, joints, where=str(path))


def _number(entry: Mapping[str, Any], key: str, where: str, default: float | None = None) -> float:
    if key not in entry:
        if default is None:
            raise MotorSpecError(f"{where}: missing {key!r}; add it to the motors file")
        return default
    value = entry[key]
    if isinstance(value, str) and value.strip().lower() in ("inf", ".inf"):
        return math.inf
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise MotorSpecError(f"{where}: {key!r} must be a number, got {value!r}; fix the motors file")
    return float(value)


def _check_keys(entry: Any, allowed: set[str], where: str) -> Mapping[str, Any]:
    if not isinstance(entry, Mapping):
        raise MotorSpecError(f"{where}: expected a mapping of keys, got {type(entry).__name__}; fix the motors file")
    unknown = sorted(set(entry) - allowed)
    if unknown:
        raise MotorSpecError(f"{where}: unknown key(s) {unknown}; allowed keys are {sorted(allowed)}")
    return entry


def _limits(joint: UrdfJoint, entry: Mapping[str, Any], motor: MotorSpec | None, where: str) -> JointLimits:
    spec = _check_keys(entry.get("limits", {}) or {}, _LIMIT_KEYS, f"{where}.limits")
    lower = joint.lower
    upper = joint.upper
    if "lower_deg" in spec:
        lower = math.radians(_number(spec, "lower_deg", where))
    if "lower" in spec:
        lower = _number(spec, "lower", where)
    if "upper_deg" in spec:
        upper = math.radians(_number(spec, "upper_deg", where))
    if "upper" in spec:
        upper = _number(spec, "upper", where)
    velocity = _number(spec, "velocity", where, joint.velocity)
    acceleration = _number(spec, "acceleration", where, math.inf)
    torque = min(_number(spec, "torque", where, math.inf), joint.effort,
                 motor.torque_limit if motor is not None else math.inf)
    return JointLimits(lower, upper, velocity, acceleration, torque, joint=joint.name)


def parse_motors(data: Any, joints: Iterable[UrdfJoint], where: str = "<motors>") -> dict[str, JointDrive]:
    """Build the per-joint drives from already-parsed YAML data (see :func:`load_motors`)."""
    joints = tuple(joints)
    by_name = {j.name: j for j in joints}
    if data is None:
        data = {}
    top = _check_keys(data, {"robot", "defaults", "joints", "description"}, where)
    defaults = _check_keys(top.get("defaults", {}) or {}, _MOTOR_KEYS, f"{where}: defaults")
    entries = top.get("joints", {}) or {}
    if not isinstance(entries, Mapping):
        raise MotorSpecError(f"{where}: 'joints' must map joint names to entries; fix the motors file")
    unknown = sorted(set(entries) - set(by_name))
    if unknown:
        raise MotorSpecError(
            f"{where}: joint(s) {unknown} are not movable joints of the robot; the robot has {sorted(by_name)}"
        )
    drives: dict[str, JointDrive] = {}
    try:
        for joint in joints:
            drives[joint.name] = _drive(joint, entries.get(joint.name), defaults, where)
    except MotorSpecError as exc:
        message = str(exc)
        raise MotorSpecError(message if message.startswith(where) else f"{where}: {message}") from None
    return drives


def _drive(joint: UrdfJoint, raw: Any, defaults: Mapping[str, Any], where: str) -> JointDrive:
    entry_where = f"{where}: joints.{joint.name}"
    entry = dict(defaults)
    if raw is not None:
        entry.update(_check_keys(raw, _MOTOR_KEYS, entry_where))
    motor = None
    if "gear_ratio" in entry or "torque_constant" in entry:
        motor = MotorSpec(
            gear_ratio=_number(entry, "gear_ratio", entry_where),
            torque_constant=_number(entry, "torque_constant", entry_where),
            rotor_inertia=_number(entry, "rotor_inertia", entry_where, 0.0),
            current_limit=_number(entry, "current_limit", entry_where, math.inf),
            joint=joint.name,
        )
    fric = _check_keys(entry.get("friction", {}) or {}, _FRICTION_KEYS, f"{entry_where}.friction")
    friction = FrictionSpec(
        viscous=_number(fric, "viscous", entry_where, 0.0),
        coulomb=_number(fric, "coulomb", entry_where, 0.0),
        offset=_number(fric, "offset", entry_where, 0.0),
        load_coulomb=_number(fric, "load_coulomb", entry_where, 0.0),
    )
    return JointDrive(motor, friction, _limits(joint, entry, motor, entry_where))
