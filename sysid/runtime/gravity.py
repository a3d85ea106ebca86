"""Gravity compensation: the static torque Ĝ(q) + f̂_o as a feed-forward term.

Seed 001 ends with the arm moving "fast and smoothly in the first place", stopping "in the
middle way for about 2 seconds" and then moving "relatively slowly and even jerkily" to the
target, and names the cause: no compensation of gravity. A PID alone carries the gravity
load with its integral, which must first wind up — the stop — and then creeps against
Coulomb friction — the jerky end. The feed-forward here gives the loop the load up front::

    τ_ff(q) = Ĝ(q) + f̂_o          (DESIGN.md's sign: the torque the motor must give)

from identified parameters (``params.json`` of ``sysid fit``: the identified link
inertias, so Ĝ uses the identified masses and first moments, plus an identified friction
offset when the fit had one) or from the nominal model (what a designer has before any
identification).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from sysid.errors import InputError
from sysid.regressor.identified import IdentifiedModel
from sysid.model.robot import RobotSpec

__all__ = ["GRAVITY_SOURCES", "GravityCompensation"]

#: What a reach's feed-forward can come from.
GRAVITY_SOURCES: tuple[str, ...] = ("none", "nominal", "identified")


@dataclass(frozen=True, eq=False)
class GravityCompensation:
    """A static-torque model Ĝ(q) + f̂_o of a robot's identified joints.

    Attributes:
        source: ``"nominal"`` or ``"identified"``.
        joints: joint names, the order of q and of the torque.
        model: pinocchio model (reduced to ``joints``) with the inertias to use.
        offset: (n,) constant friction offset f̂_o [N·m] (zero when not identified).
        label: where the parameters came from (``nominal`` or the params file path).

    Raises:
        InputError: an unknown source, or sizes that do not match the model.
    """

    source: str
    joints: tuple[str, ...]
    model: pin.Model
    offset: np.ndarray
    label: str = ""
    _data: pin.Data = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.source not in GRAVITY_SOURCES[1:]:
            raise InputError(f"gravity source: expected nominal or identified, got {self.source!r}")
        n = len(self.joints)
        offset = np.array(self.offset, dtype=float).reshape(-1)
        if self.model.nv != n or offset.shape != (n,) or not np.isfinite(offset).all():
            raise InputError(f"gravity compensation: model has {self.model.nv} joints, {n} names and "
                             f"{offset.size} offsets; build it with nominal() or identified()")
        offset.setflags(write=False)
        object.__setattr__(self, "joints", tuple(self.joints))
        object.__setattr__(self, "offset", offset)
        object.__setattr__(self, "_data", self.model.createData())

    @classmethod
    def nominal(cls, robot: RobotSpec) -> GravityCompensation:
        """Compensation from the robot's nominal model (URDF inertias, nominal friction offset)."""
        return cls("nominal", robot.joints, robot.model.copy(),
                   np.array([f.offset for f in robot.friction], dtype=float), "nominal")

    @classmethod
    def identified(cls, params: IdentifiedModel | str | Path, robot: RobotSpec) -> GravityCompensation:
        """Compensation from identified parameters.

        Args:
            params: an identified model (in memory or loaded), or the path of a params file
                (``sysid fit -o params.json``).
            robot: the robot the parameters were fitted on (same identified joints).

        Raises:
            InputError: the file is missing or malformed.
            JointMismatchError: the file was fitted on another robot or other joints.
        """
        label = str(params) if isinstance(params, (str, Path)) else "params"
        loaded = IdentifiedModel.load(params) if isinstance(params, (str, Path)) else params
        loaded.check_robot(robot, label)
        return cls("identified", robot.joints, loaded.pinocchio_model(robot), loaded.friction_arrays()["fo"], label)

    @property
    def n_joints(self) -> int:
        """Number of joints n."""
        return len(self.joints)

    def torque(self, q: np.ndarray) -> np.ndarray:
        """Ĝ(q) + f̂_o [N·m].

        Args:
            q: (n,) or (N, n) joint positions [rad], model order.

        Returns:
            (n,) or (N, n) static torque [N·m].
        """
        q = np.asarray(q, dtype=float)
        if q.shape[-1:] != (self.n_joints,) or q.ndim > 2:
            raise InputError(f"gravity compensation: expected q of shape ({self.n_joints},) or (N, "
                             f"{self.n_joints}) [rad], got {q.shape}")
        if q.ndim == 2:
            return np.array([self.torque(row) for row in q]).reshape(q.shape)
        return pin.computeGeneralizedGravity(self.model, self._data, q).copy() + self.offset

    __call__ = torque

    def describe(self) -> dict:
        """JSON-friendly description."""
        return {"source": self.source, "label": self.label, "joints": list(self.joints),
                "offset_Nm": dict(zip(self.joints, self.offset.tolist()))}
