"""The linear-in-parameters joint torque model, eq. 4: ``tau = Y(q, dq, ddq) · phi``.

Columns: for each identified joint's link (in joint order) pinocchio's ten standard inertial
parameters ``[m, mx, my, mz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz]`` (first moments m·c and the
inertia about the link frame origin, in the link frame), then per joint the friction/motor
terms of its :class:`FrictionModel`. Parameter names are ``link.m``, ``joint.fv`` and so on.

The reflected rotor inertia (armature) is part of the robot model. Where a joint does not
identify it (no ``Ia`` column) it is a known torque ``Ia_nominal · ddq`` that
:meth:`Regressor.known_torque` returns, so that always
``Y · phi + known_torque == RNEA(q, dq, ddq) + tau_f`` with RNEA including the armature.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from sysid.errors import InputError
from sysid.model.robot import RobotSpec
from sysid.regressor.friction import FrictionModel

__all__ = ["Regressor", "INERTIAL_NAMES"]

#: Suffixes of the ten inertial parameters of a link, pinocchio's order.
INERTIAL_NAMES: tuple[str, ...] = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")


def _as_samples(name: str, array: np.ndarray, n: int) -> np.ndarray:
    array = np.asarray(array, dtype=float)
    if array.ndim == 1:
        array = array[None, :]
    if array.ndim != 2 or array.shape[1] != n:
        raise InputError(f"{name} must have shape (N, {n}) (samples along axis 0), got {array.shape}")
    return array


@dataclass(frozen=True)
class Regressor:
    """Regressor of a robot's identified joints.

    Attributes:
        robot: the robot (its reduced model is used).
        friction: friction/motor terms per joint; defaults to viscous + Coulomb everywhere.
    """

    robot: RobotSpec
    friction: FrictionModel | None = None
    names: tuple[str, ...] = field(init=False)
    n_inertial: int = field(init=False)

    def __post_init__(self) -> None:
        friction = self.friction or FrictionModel.uniform(self.robot.joints)
        if friction.joints != self.robot.joints:
            raise InputError(
                f"friction model joints {list(friction.joints)} differ from the robot's {list(self.robot.joints)}"
            )
        inertial = tuple(f"{link}.{p}" for link in self.robot.link_names for p in INERTIAL_NAMES)
        object.__setattr__(self, "friction", friction)
        object.__setattr__(self, "names", inertial + friction.names)
        object.__setattr__(self, "n_inertial", len(inertial))

    @property
    def n_joints(self) -> int:
        """Number of identified joints n."""
        return self.robot.dof

    @property
    def n_params(self) -> int:
        """Number of standard parameters p."""
        return len(self.names)

    def nominal(self) -> np.ndarray:
        """Standard parameters of the nominal model, shape (p,), SI units."""
        model = self.robot.model
        inertial = np.concatenate([model.inertias[j].toDynamicParameters() for j in range(1, model.njoints)])
        values = {"fo": lambda i: self.robot.friction[i].offset,
                  "fv": lambda i: self.robot.friction[i].viscous,
                  "fc": lambda i: self.robot.friction[i].coulomb,
                  "Ia": lambda i: float(model.armature[i])}
        fr = [values[t](i) for i, terms in enumerate(self.friction.terms) for t in terms]
        return np.concatenate([inertial, np.array(fr, dtype=float)])

    def armature_known(self) -> np.ndarray:
        """Armature [kg·m²] treated as known (joints without an ``Ia`` column), shape (n,)."""
        arm = np.array(self.robot.model.armature, dtype=float).copy()
        for i in range(self.n_joints):
            if self.friction.has(i, "Ia"):
                arm[i] = 0.0
        return arm

    def matrix(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """The regressor for a batch of samples.

        Args:
            q: (N, n) positions [rad]; dq: (N, n) velocities [rad/s]; ddq: (N, n)
                accelerations [rad/s²]. A single sample may be given as (n,).

        Returns:
            (N, n, p): ``Y[k] @ phi`` is the joint torque [N·m] of sample k.
        """
        n = self.n_joints
        q = _as_samples("q", q, n)
        dq = _as_samples("dq", dq, n)
        ddq = _as_samples("ddq", ddq, n)
        if not (q.shape == dq.shape == ddq.shape):
            raise InputError(f"q, dq, ddq must have the same shape, got {q.shape}, {dq.shape}, {ddq.shape}")
        model = self.robot.model
        data = model.createData()
        out = np.empty((q.shape[0], n, self.n_params))
        for k in range(q.shape[0]):
            out[k, :, : self.n_inertial] = pin.computeJointTorqueRegressor(model, data, q[k], dq[k], ddq[k])
        out[:, :, self.n_inertial:] = self.friction.columns(dq, ddq)
        return out

    def stacked(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """Eq. 5: the regressors of N samples stacked into shape (N·n, p), sample-major."""
        y = self.matrix(q, dq, ddq)
        return y.reshape(-1, self.n_params)

    def known_torque(self, ddq: np.ndarray) -> np.ndarray:
        """Torque [N·m] of the known (not identified) armature, shape (N, n)."""
        ddq = _as_samples("ddq", ddq, self.n_joints)
        return ddq * self.armature_known()

    def torque(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray, phi: np.ndarray) -> np.ndarray:
        """Joint torque ``Y·phi + known`` [N·m], shape (N, n), for parameters phi of shape (p,)."""
        phi = np.asarray(phi, dtype=float)
        if phi.shape != (self.n_params,):
            raise InputError(f"phi must have shape ({self.n_params},), got {phi.shape}")
        return self.matrix(q, dq, ddq) @ phi + self.known_torque(ddq)
