"""The identified dynamics the runtime uses: M, C, G and friction from params.json.

The runtime never falls back to the nominal model silently: :func:`identified_dynamics` builds
it from a params file, :func:`nominal_dynamics` only when asked for by name.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from sysid.errors import InputError
from sysid.model.robot import RobotSpec
from sysid.regressor.friction import DEFAULT_COULOMB_EPS, coulomb_shape

__all__ = ["RigidBodyModel", "identified_dynamics", "nominal_dynamics"]


@dataclass(frozen=True)
class RigidBodyModel:
    """A pinocchio model (armature included) plus per-joint friction, for the runtime.

    Attributes:
        joints: joint names, the model's order.
        model: pinocchio model of the identified joints.
        fv, fc, fo: (n,) viscous [N·m·s/rad], Coulomb [N·m] and offset [N·m] friction.
        coulomb_eps: velocity scale of the smooth Coulomb shape [rad/s].
        source: ``params:<file>``, ``nominal`` or ``truth``.
    """

    joints: tuple[str, ...]
    model: pin.Model
    fv: np.ndarray
    fc: np.ndarray
    fo: np.ndarray
    coulomb_eps: float = DEFAULT_COULOMB_EPS
    source: str = ""
    data: pin.Data = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        n = len(self.joints)
        if self.model.nv != n:
            raise InputError(f"model has {self.model.nv} joints, {n} names were given")
        for name in ("fv", "fc", "fo"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != (n,):
                raise InputError(f"friction {name} must have shape ({n},), got {value.shape}")
            object.__setattr__(self, name, value)
        object.__setattr__(self, "data", self.model.createData())

    def friction(self, dq: np.ndarray) -> np.ndarray:
        """τ_f(q̇) [N·m], any leading shape (..., n)."""
        return self.fv * dq + self.fc * coulomb_shape(dq, self.coulomb_eps) + self.fo

    def momentum_terms(self, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Generalised momentum p = M(q)q̇ and h = Cᵀ(q, q̇)q̇ − G(q), each (n,), for one sample."""
        m, d = self.model, self.data
        mass = pin.crba(m, d, q)
        mass = np.triu(mass) + np.triu(mass, 1).T
        coriolis = pin.computeCoriolisMatrix(m, d, q, dq)
        gravity = pin.computeGeneralizedGravity(m, d, q)
        return mass @ dq, coriolis.T @ dq - gravity

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """G(q) [N·m] for one sample (n,)."""
        return pin.computeGeneralizedGravity(self.model, self.data, q).copy()

    def inverse_dynamics(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """M q̈ + C q̇ + G + τ_f [N·m] for one sample (n,)."""
        return pin.rnea(self.model, self.data, q, dq, ddq) + self.friction(dq)


def identified_dynamics(robot: RobotSpec, params_path) -> RigidBodyModel:
    """The dynamics identified in a params.json, for the robot's identified joints."""
    from sysid.export.params import load_params

    params = load_params(params_path)
    model = params.model(robot)
    fr = params.friction_arrays()
    return RigidBodyModel(robot.joints, model, fr["fv"], fr["fc"], fr["fo"],
                          float(params.content["friction_model"]["coulomb_eps"]), f"params:{params_path}")


def nominal_dynamics(robot: RobotSpec) -> RigidBodyModel:
    """The nominal model (URDF inertias, motors file friction); only when asked for by name."""
    fv = np.array([f.viscous for f in robot.friction])
    fc = np.array([f.coulomb for f in robot.friction])
    fo = np.array([f.offset for f in robot.friction])
    return RigidBodyModel(robot.joints, robot.model.copy(), fv, fc, fo, DEFAULT_COULOMB_EPS, "nominal")
