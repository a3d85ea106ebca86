"""The drives a fit used, kept in params.json so the identified model is self-contained.

A fit converts current to torque with each joint's gear ratio and torque constant, takes the
rotor inertia as known armature, starts from the motors file's nominal friction and keeps
the trajectory inside the joint limits. params.json (schema ``sysid.params/2``) holds these
as its ``drives`` block, one entry per movable joint in the motors-file format
(:mod:`sysid.model.motors_yaml`)::

    "drives": {"shoulder_pan_joint": {"gear_ratio": 100.0, "torque_constant": 0.12,
               "rotor_inertia": 6.7e-05, "current_limit": 12.0,
               "friction": {"viscous": 0.5, "coulomb": 1.0, "offset": 0.0, "load_coulomb": 0.0},
               "limits": {"lower": -6.28, "upper": 6.28, "velocity": 3.15, "torque": 150.0}}, ...}

so the report, replay, scenarios, exports and the payload and drive-gain fits rebuild the
robot the fit ran on without a ``--motors`` (:func:`drives_data`), and a ``--motors`` given
later is checked against it field by field (:func:`check_drives`). Files of schema
``sysid.params/1`` have no such block: their ``motors`` block, joint limits and the nominal
friction of the standard parameters give the same entries.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from sysid.errors import MotorSpecError

__all__ = ["MOTOR_FIELDS", "check_drives", "drives_block", "drives_data", "no_motors_message", "robot_with_drives"]

#: The motor fields of a drive entry, in the motors file's order.
MOTOR_FIELDS = ("gear_ratio", "torque_constant", "rotor_inertia", "current_limit")
_FRICTION_FIELDS = ("viscous", "coulomb", "offset", "load_coulomb")
_LIMIT_FIELDS = ("lower", "upper", "velocity", "acceleration", "torque")
#: Nominal friction in the standard parameters (``joint.fv``, ...) → the motors file's friction key.
_NOMINAL_TERMS = {"fv": "viscous", "fc": "coulomb", "fo": "offset", "fl": "load_coulomb"}
#: Two values are the same when they agree to this relative tolerance: params.json stores the
#: floats the fit used (JSON keeps 17 digits), a motors file read again gives the same floats;
#: 1e-9 leaves room for a degree limit converted on another platform, nothing more.
_REL_TOL = 1e-9


def _number_or_inf(value: float) -> float | str:
    """A float for JSON; ``"inf"`` for an unlimited value (the motors file's spelling)."""
    return float(value) if math.isfinite(value) else "inf"


def _entry(drive) -> dict[str, Any]:
    """One joint's drive as a motors-file entry."""
    entry: dict[str, Any] = {}
    if drive.motor is not None:
        motor = drive.motor
        entry.update(gear_ratio=float(motor.gear_ratio), torque_constant=float(motor.torque_constant),
                     rotor_inertia=float(motor.rotor_inertia), current_limit=_number_or_inf(motor.current_limit))
    entry["friction"] = {k: float(getattr(drive.friction, k)) for k in _FRICTION_FIELDS}
    limits = drive.limits
    entry["limits"] = {k: float(getattr(limits, k)) for k in ("lower", "upper") if math.isfinite(getattr(limits, k))}
    entry["limits"].update({k: _number_or_inf(getattr(limits, k)) for k in ("velocity", "acceleration", "torque")})
    return entry


def drives_block(robot) -> dict[str, dict[str, Any]]:
    """params.json's ``drives`` block: every movable joint's drive of ``robot`` (a
    :class:`sysid.model.RobotSpec`) as a motors-file entry."""
    return {joint: _entry(robot.drives[joint]) for joint in robot.movable}


def _legacy_block(model) -> dict[str, dict[str, Any]]:
    """The ``drives`` entries of a ``sysid.params/1`` file: motors block, limits, nominal friction."""
    out: dict[str, dict[str, Any]] = {}
    for joint, limits in (model.limits or {}).items():
        out[joint] = {"limits": {k: ("inf" if v is None and k not in ("lower", "upper") else v)
                                 for k, v in limits.items() if v is not None or k not in ("lower", "upper")}}
    nominal = dict(zip(model.standard.names, model.standard.nominal))
    for joint in model.joints:
        entry = out.setdefault(joint, {})
        motor = model.motors.get(joint)
        if motor:
            entry.update({k: ("inf" if motor.get(k) is None else float(motor[k])) for k in MOTOR_FIELDS
                          if k in motor or k == "current_limit"})
        entry["friction"] = {key: float(nominal.get(f"{joint}.{term}", 0.0)) for term, key in _NOMINAL_TERMS.items()}
    return out


def drives_data(model) -> dict[str, Any]:
    """The motors-file data (``{"joints": {...}}``) of an identified model's drives: its
    ``drives`` block, or for an older file the entries rebuilt from its other blocks."""
    block = model.drives if model.drives is not None else _legacy_block(model)
    return {"joints": {joint: dict(entry) for joint, entry in block.items()}}


def no_motors_message(joints, where: str) -> str:
    """The one warning line for joints without a motor: what is assumed and how to give them."""
    return (f"{where}: no motors for joint(s) {list(joints)}: sysid assumes gear ratio 1 and torque constant "
            "1 N·m/A (the logs' torque is taken as is) and no rotor inertia; give them with --motors motors.yaml "
            "(gear_ratio, torque_constant, rotor_inertia, current_limit per joint; format: README, 'The motors file')")


def _same(a: float, b: float) -> bool:
    if math.isinf(a) or math.isinf(b):
        return a == b
    return abs(a - b) <= _REL_TOL * max(abs(a), abs(b), 1e-12)


def _differences(joint: str, given, fitted) -> list[str]:
    """The fields where two :class:`sysid.model.motors_yaml.JointDrive` of one joint differ."""
    out = []
    if (given.motor is None) != (fitted.motor is None):
        has = "a motor" if fitted.motor is not None else "no motor"
        out.append(f"joint {joint}: the fit had {has}, --motors gives {'none' if given.motor is None else 'one'}")
    elif given.motor is not None:
        out += [f"joint {joint} {k}: --motors gives {getattr(given.motor, k):g}, the fit used "
                f"{getattr(fitted.motor, k):g}" for k in MOTOR_FIELDS
                if not _same(float(getattr(given.motor, k)), float(getattr(fitted.motor, k)))]
    out += [f"joint {joint} friction.{k}: --motors gives {getattr(given.friction, k):g}, the fit used "
            f"{getattr(fitted.friction, k):g}" for k in _FRICTION_FIELDS
            if not _same(float(getattr(given.friction, k)), float(getattr(fitted.friction, k)))]
    out += [f"joint {joint} limits.{k}: --motors gives {getattr(given.limits, k):g}, the fit used "
            f"{getattr(fitted.limits, k):g}" for k in _LIMIT_FIELDS
            if not _same(float(getattr(given.limits, k)), float(getattr(fitted.limits, k)))]
    return out


def check_drives(given: Mapping[str, Any], fitted: Mapping[str, Any], joints, where: str = "params") -> None:
    """Refuse a motors file that disagrees with the one the fit used, on the identified joints.

    Args:
        given: joint → :class:`~sysid.model.motors_yaml.JointDrive` of the ``--motors`` given now.
        fitted: joint → the drive params.json holds.
        joints: the identified joints (locked joints' motors play no part).
        where: the params file, for the message.

    Raises:
        MotorSpecError: one line naming the first differing field and joint (and how many more).
    """
    problems = [p for j in joints if j in given and j in fitted for p in _differences(j, given[j], fitted[j])]
    if problems:
        more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
        raise MotorSpecError(f"--motors disagrees with the motors {where} was fitted with: {problems[0]}{more}; "
                             "leave --motors out (params.json carries the fit's motors) or re-run sysid fit with "
                             "this file")


def robot_with_drives(model, robot, motors_given: bool, where: str = "params"):
    """``robot`` (a :class:`sysid.model.RobotSpec` a command loaded, the model's identified joints)
    with the drives ``model`` was fitted with, or itself when ``motors_given`` and its drives agree.

    Args:
        model: the :class:`~sysid.regressor.identified.IdentifiedModel`.
        robot: the robot; motors_given: the user gave ``--motors`` now; where: the params file.

    Raises:
        MotorSpecError: ``--motors`` disagrees with the fit's drives (:func:`check_drives`).
    """
    from dataclasses import replace

    from sysid.model.motors_yaml import parse_motors
    from sysid.model.urdf import parse_urdf

    _, urdf_joints = parse_urdf(robot.urdf, robot.source or robot.name)
    data = drives_data(model)["joints"]
    fitted = parse_motors({"joints": {j: e for j, e in data.items() if j in robot.drives}}, urdf_joints, where)
    fitted = {j: d for j, d in fitted.items() if j in data}
    if motors_given:
        check_drives(robot.drives, fitted, model.joints, where)
        return robot
    return replace(robot, drives={**robot.drives, **fitted})
