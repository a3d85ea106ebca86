"""Loading a URDF into pinocchio, with errors a user can act on.

sysid identifies fixed-base arms whose movable joints have one degree of freedom and one
configuration variable (URDF ``revolute`` and ``prismatic``). Continuous joints (two
configuration variables in pinocchio) and floating bases are refused with a message that
says what to change.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import pinocchio as pin

from sysid.errors import ModelError
from sysid.model.urdf_checks import check_inertials
from sysid.quiet import captured_fds

__all__ = ["MAX_JOINTS", "UrdfJoint", "parse_urdf", "read_urdf_text"]

_SUPPORTED = ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned",
              "JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned")


@dataclass(frozen=True)
class UrdfJoint:
    """What the URDF says about one movable joint, SI units.

    Attributes:
        name: joint name.
        lower: lower position limit [rad or m] (-inf when absent).
        upper: upper position limit [rad or m] (+inf when absent).
        velocity: velocity limit [rad/s or m/s] (inf when absent or zero).
        effort: effort limit [N·m or N] (inf when absent or zero).
    """

    name: str
    lower: float
    upper: float
    velocity: float
    effort: float


#: The most joints (fixed ones included) a URDF may hold: far above any arm or humanoid, and
#: below the sizes whose regressor and pinocchio data no longer fit in memory.
MAX_JOINTS = 200


def read_urdf_text(path: str | Path) -> str:
    """Read a URDF file, raising :class:`ModelError` with the path when it cannot be read."""
    from sysid.model.xml_text import read_xml_text

    path = Path(path)
    if not os.path.lexists(path):
        raise ModelError(f"{path}: URDF file not found; give the path of an existing .urdf file or a bundled robot name")
    return read_xml_text(path, "URDF")  # a regular file within the size limit, without entities


def _position_limit(value: float, default: float) -> float:
    value = float(value)
    return value if math.isfinite(value) and abs(value) < 1e10 else default


def _rate_limit(value: float) -> float:
    """URDF velocity/effort limits: absent, zero or huge mean unlimited."""
    value = abs(float(value))
    return value if math.isfinite(value) and 0.0 < value < 1e10 else math.inf


def parse_urdf(text: str, where: str = "<urdf>") -> tuple[pin.Model, tuple[UrdfJoint, ...]]:
    """Build a fixed-base pinocchio model from URDF text.

    Args:
        text: the URDF XML.
        where: file name or label for error messages.

    Returns:
        The pinocchio model (gravity -9.81 m/s² along the URDF base z axis) and the movable
        joints in model order with their URDF limits.

    Raises:
        ModelError: malformed XML, no movable joint, an unsupported joint type, or a link whose
            inertial is not finite (:func:`sysid.model.urdf_checks.check_inertials`).
    """
    from sysid.model.xml_text import check_xml_text

    if "<robot" not in text:
        raise ModelError(f"{where}: not a URDF (no <robot> element); give a URDF file")
    check_inertials(text, where)  # urdfdom would drop a non-finite inertial: a massless link
    check_xml_text(text, where)  # no entity declarations: pinocchio and ElementTree see the same text
    if text.count("<joint") > MAX_JOINTS:  # before pinocchio sizes its data for every one of them
        raise ModelError(f"{where}: the URDF has {text.count('<joint'):,} joints, more than the {MAX_JOINTS} sysid "
                         "identifies; lock or remove the joints that are not identified (a sub-tree of the robot)")
    model = None
    with captured_fds(2) as captured:
        try:
            model = pin.buildModelFromXML(text)
        except Exception as exc:  # pinocchio raises ValueError/RuntimeError with multi-line text
            failure = " ".join(str(exc).split())[:200]
    if model is None:
        errors = [line for line in captured if line.startswith("Error:")]
        detail = errors[0].removeprefix("Error:").strip() if errors else failure
        raise ModelError(f"{where}: malformed URDF ({detail}); fix the XML so that pinocchio can parse it")
    if model.njoints <= 1:
        raise ModelError(f"{where}: the URDF has no movable joint; sysid needs revolute or prismatic joints")
    joints = []
    for jid in range(1, model.njoints):
        jmodel = model.joints[jid]
        name = model.names[jid]
        if jmodel.shortname() not in _SUPPORTED or jmodel.nq != 1:
            raise ModelError(
                f"{where}: joint {name!r} is {jmodel.shortname()}; sysid supports revolute and prismatic joints "
                "with one coordinate (make continuous joints revolute with limits)"
            )
        iq = jmodel.idx_q
        iv = jmodel.idx_v
        lower = _position_limit(model.lowerPositionLimit[iq], -math.inf)
        upper = _position_limit(model.upperPositionLimit[iq], math.inf)
        if lower == upper == 0.0:  # <limit> without lower/upper (a continuous axis): no position limits
            lower, upper = -math.inf, math.inf
        velocity = _rate_limit(model.velocityLimit[iv])
        effort = _rate_limit(model.effortLimit[iv])
        joints.append(UrdfJoint(name, lower, upper, velocity, effort))
    return model, tuple(joints)
