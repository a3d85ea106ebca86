"""`RobotSpec`: a pinocchio model, its drives, and which joints are identified.

The EveR6 paper identifies joints 1, 2 and 4 of each arm and keeps the others still. A
:class:`RobotSpec` holds the full model and a reduced one: the identified joints move, every
other movable joint is locked at a given angle and its links are merged rigidly into the
link of the nearest identified joint above it (pinocchio's ``buildReducedModel``). Every
computation downstream (regressor, simulation, observer) runs on the reduced model, whose
joint order is pinocchio's depth-first order of the URDF tree.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
import pinocchio as pin

from sysid.errors import InputError, JointMismatchError, LimitViolationError
from sysid.model.drives import FrictionSpec, JointLimits, MotorSpec
from sysid.model.motors_yaml import JointDrive, load_motors, parse_motors
from sysid.model.urdf import parse_urdf, read_urdf_text
from sysid.model.urdf_checks import mimic_joints

__all__ = ["RobotSpec", "robot_from_urdf"]


def _default_lock(limits: JointLimits) -> float:
    """Zero if the joint's range allows it, else the nearest position limit [rad]."""
    return float(min(max(0.0, limits.lower), limits.upper))


@dataclass(frozen=True)
class RobotSpec:
    """A robot as sysid uses it.

    Attributes:
        name: robot name (bundled name or the URDF's robot name).
        urdf: the URDF XML text (kept so exports can rewrite it).
        drives: motor, nominal friction and limits of every movable joint of the full model.
        joints: the identified (moving) joints, in model order. Empty means all movable joints
            but the URDF's ``<mimic>`` joints (locked: sysid identifies independent joints only).
        locked: angle [rad] of every other movable joint; missing ones default to 0 (or the
            nearest limit when 0 is out of range).
        source: where the robot came from (file path or ``bundled:NAME``), for metadata.
    """

    name: str
    urdf: str
    drives: Mapping[str, JointDrive]
    joints: tuple[str, ...] = ()
    locked: Mapping[str, float] = field(default_factory=dict)
    source: str = ""
    full_model: pin.Model = field(init=False, repr=False, compare=False)
    model: pin.Model = field(init=False, repr=False, compare=False)
    movable: tuple[str, ...] = field(init=False, repr=False, compare=False)
    _link_names: tuple[str, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        full, urdf_joints = parse_urdf(self.urdf, self.source or self.name)
        movable = tuple(j.name for j in urdf_joints)
        missing = sorted(set(movable) - set(self.drives))
        if missing:
            raise JointMismatchError(f"robot {self.name!r}: no drive data for joint(s) {missing}")
        mimics = {k: v for k, v in mimic_joints(self.urdf).items() if k in movable}
        follower = sorted(set(self.joints) & set(mimics))
        if follower:
            raise JointMismatchError(
                f"robot {self.name!r}: joint {follower[0]} mimics {mimics[follower[0]]} in the URDF; sysid identifies "
                "independent joints only: leave it out of --joints (it is then locked; --lock sets its angle)")
        requested = tuple(self.joints) or tuple(j for j in movable if j not in mimics)
        unknown = sorted(set(requested) - set(movable))
        if unknown:
            raise JointMismatchError(
                f"robot {self.name!r}: unknown joint(s) {unknown}; movable joints are {list(movable)}"
            )
        if len(set(requested)) != len(requested):
            raise JointMismatchError(f"robot {self.name!r}: joint list {list(requested)} names a joint twice")
        joints = tuple(j for j in movable if j in requested)  # model order
        bad_lock = sorted(set(self.locked) - (set(movable) - set(joints)))
        if bad_lock:
            raise JointMismatchError(
                f"robot {self.name!r}: cannot lock {bad_lock}: a locked joint must be movable and not identified"
            )
        locked: dict[str, float] = {}
        for name in movable:
            if name in joints:
                continue
            limits = self.drives[name].limits
            angle = float(self.locked.get(name, _default_lock(limits)))
            if not (limits.lower - 1e-9 <= angle <= limits.upper + 1e-9) or not math.isfinite(angle):
                raise LimitViolationError(
                    f"robot {self.name!r}: lock angle of {name} is {math.degrees(angle):.3f} deg, outside its range "
                    f"[{math.degrees(limits.lower):.3f}, {math.degrees(limits.upper):.3f}] deg; choose an angle inside it"
                )
            locked[name] = angle
        q_ref = pin.neutral(full)
        for name, angle in locked.items():
            q_ref[full.joints[full.getJointId(name)].idx_q] = angle
        lock_ids = [full.getJointId(name) for name in locked]
        model = pin.buildReducedModel(full, lock_ids, q_ref) if lock_ids else full.copy()
        for name in joints:
            motor = self.drives[name].motor
            model.armature[model.joints[model.getJointId(name)].idx_v] = motor.armature if motor else 0.0
        object.__setattr__(self, "joints", joints)
        object.__setattr__(self, "locked", locked)
        object.__setattr__(self, "full_model", full)
        object.__setattr__(self, "model", model)
        object.__setattr__(self, "movable", movable)
        object.__setattr__(self, "_link_names", tuple(_child_link(model, name) for name in joints))

    # ----------------------------------------------------------------- selection
    def select(self, joints: Iterable[str] | None = None, locked: Mapping[str, float] | None = None) -> RobotSpec:
        """The same robot with other identified joints and/or lock angles [rad].

        Lock angles not given are kept for the joints that stay locked.
        """
        new_joints = tuple(joints) if joints is not None else self.joints
        new_locked = {k: v for k, v in self.locked.items() if k not in new_joints}
        new_locked.update(locked or {})
        return replace(self, joints=new_joints, locked=new_locked)

    # ----------------------------------------------------------------- views
    @property
    def dof(self) -> int:
        """Number of identified joints n."""
        return len(self.joints)

    @property
    def link_names(self) -> tuple[str, ...]:
        """Name of the child link of each identified joint (carries its merged locked links)."""
        return self._link_names

    @property
    def motors(self) -> tuple[MotorSpec | None, ...]:
        """Motor of each identified joint (None when the motors file gives none)."""
        return tuple(self.drives[j].motor for j in self.joints)

    @property
    def friction(self) -> tuple[FrictionSpec, ...]:
        """Nominal friction of each identified joint."""
        return tuple(self.drives[j].friction for j in self.joints)

    @property
    def limits(self) -> tuple[JointLimits, ...]:
        """Limits of each identified joint."""
        return tuple(self.drives[j].limits for j in self.joints)

    def limit_arrays(self) -> dict[str, np.ndarray]:
        """Limits of the identified joints as arrays of shape (n,): lower, upper [rad],
        velocity [rad/s], acceleration [rad/s²], torque [N·m] (inf where unlimited)."""
        keys = ("lower", "upper", "velocity", "acceleration", "torque")
        return {k: np.array([getattr(lim, k) for lim in self.limits], dtype=float) for k in keys}

    def torque_per_amp(self) -> np.ndarray:
        """N·K [N·m/A] of each identified joint, shape (n,).

        Raises:
            InputError: a joint has no motor in the motors file.
        """
        missing = [j for j, m in zip(self.joints, self.motors) if m is None]
        if missing:
            raise InputError(
                f"robot {self.name!r}: no motor (gear_ratio, torque_constant) for {missing}; add them to the motors file"
            )
        return np.array([m.torque_per_amp for m in self.motors], dtype=float)

    def q_full(self, q: np.ndarray) -> np.ndarray:
        """Full-model configuration from identified-joint angles.

        Args:
            q: (n,) or (N, n) identified joint positions [rad].

        Returns:
            (nq_full,) or (N, nq_full) with locked joints at their lock angles.
        """
        q = np.asarray(q, dtype=float)
        out = np.tile(pin.neutral(self.full_model), q.shape[:-1] + (1,))
        for name, angle in self.locked.items():
            out[..., self.full_model.joints[self.full_model.getJointId(name)].idx_q] = angle
        for k, name in enumerate(self.joints):
            out[..., self.full_model.joints[self.full_model.getJointId(name)].idx_q] = q[..., k]
        return out

    def summary(self) -> dict:
        """JSON-friendly description: joints, limits, motors, locked angles."""
        out = {"robot": self.name, "source": self.source, "dof": self.dof,
               "movable_joints": list(self.movable), "identified_joints": list(self.joints),
               "locked_joints_deg": {k: math.degrees(v) for k, v in self.locked.items()}, "joints": []}
        for name, link in zip(self.joints, self.link_names):
            drive = self.drives[name]
            motor = drive.motor
            out["joints"].append({
                "name": name,
                "link": link,
                "limits": drive.limits.as_dict(),
                "motor": None if motor is None else {
                    "gear_ratio": motor.gear_ratio, "torque_constant": motor.torque_constant,
                    "rotor_inertia": motor.rotor_inertia,
                    "current_limit": motor.current_limit if math.isfinite(motor.current_limit) else None,
                    "armature": motor.armature},
                "friction": asdict(drive.friction),
            })
        return out


def _child_link(model: pin.Model, joint: str) -> str:
    """The URDF child link of a joint: the body frame hanging directly from the joint's frame."""
    jid = model.getJointId(joint)
    joint_frame = model.getFrameId(joint, pin.FrameType.JOINT)
    for frame in model.frames:
        if frame.type == pin.FrameType.BODY and frame.parentJoint == jid and frame.parentFrame == joint_frame:
            return frame.name
    return joint + "_link"


def robot_from_urdf(
    urdf: str | Path,
    motors: str | Path | Mapping | None = None,
    joints: Iterable[str] | None = None,
    locked: Mapping[str, float] | None = None,
    name: str | None = None,
    source: str | None = None,
) -> RobotSpec:
    """Build a :class:`RobotSpec` from a URDF file (or text) and a motors YAML.

    Args:
        urdf: path of a URDF file, or URDF XML text.
        motors: path of a motors YAML, already-parsed YAML data, or None (no motors, zero
            friction, URDF limits only).
        joints: identified joints; None means every movable joint.
        locked: lock angles [rad] of the other joints.
        name: robot name; defaults to the URDF's robot name.
        source: label recorded in metadata; defaults to the URDF path.
    """
    text = str(urdf)
    where = "<urdf text>"
    if "<robot" not in text:
        where = str(urdf)
        text = read_urdf_text(urdf)
    _, urdf_joints = parse_urdf(text, where)
    if motors is None:
        drives = parse_motors({}, urdf_joints)
    elif isinstance(motors, Mapping):
        drives = parse_motors(motors, urdf_joints)
    else:
        drives = load_motors(motors, urdf_joints)
    if name is None:
        from sysid.model.xml_text import parse_xml

        name = parse_xml(text, where).get("name", "robot")
    return RobotSpec(name=name, urdf=text, drives=drives, joints=tuple(joints or ()),
                     locked=dict(locked or {}), source=source or where)

