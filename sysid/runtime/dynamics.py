"""The identified dynamics the runtime uses: M, C, G and friction from params.json.

:meth:`RigidBodyModel.momentum_terms` is the observer's per-sample step (three pinocchio
calls); :meth:`RigidBodyModel.momentum_terms_batch` gives the same numbers for a whole log at
once, vectorised over samples (what ``sysid replay`` uses).

The runtime never falls back to the nominal model silently: :func:`identified_dynamics` builds
it from a params file, :func:`nominal_dynamics` only when asked for by name.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from sysid.errors import InputError
from sysid.model.robot import RobotSpec
from sysid.regressor.friction import DEFAULT_COULOMB_EPS, DEFAULT_STRIBECK_VELOCITY, TERM_BY_NAME, TERMS, FrictionLaw
from sysid.regressor.load import NominalGravity

__all__ = ["RigidBodyModel", "identified_dynamics", "nominal_dynamics"]


_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}
#: Samples per vectorised block of :meth:`RigidBodyModel.momentum_terms_batch` (arrays of a
#: few hundred kB that stay in cache).
_BATCH = 1024


@dataclass(frozen=True)
class _Joint:
    """What the batched recursion needs of one joint: parent index (0 = base), placement in the
    parent's frame, unit axis in its own frame, revolute or prismatic, and its link's inertia."""

    parent: int
    rotation: np.ndarray  # (3, 3)
    translation: np.ndarray  # (3,)
    axis: np.ndarray  # (3,)
    revolute: bool
    mass: float
    com: np.ndarray  # (3,) in the joint frame [m]
    inertia: np.ndarray  # (3, 3) about the com [kg·m²]


def _chain(model: pin.Model) -> tuple[_Joint, ...] | None:
    """The joints of a model of 1-DOF revolute/prismatic joints, or None for any other joint type."""
    out = []
    for j in range(1, model.njoints):
        joint = model.joints[j]
        kind = joint.shortname()
        if kind in ("JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"):
            axis, revolute = np.array(joint.extract().axis, dtype=float), kind.startswith("JointModelRevolute")
        elif kind[:-1] in ("JointModelR", "JointModelP") and kind[-1] in _AXES:
            axis, revolute = np.array(_AXES[kind[-1]]), kind[-2] == "R"
        else:
            return None
        placement, inertia = model.jointPlacements[j], model.inertias[j]
        out.append(_Joint(int(model.parents[j]), np.array(placement.rotation), np.array(placement.translation),
                          axis / np.linalg.norm(axis), revolute, float(inertia.mass), np.array(inertia.lever),
                          np.array(inertia.inertia)))
    return tuple(out)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross products of (3, N) columns."""
    out = np.empty_like(a)
    np.multiply(a[1], b[2], out=out[0])
    out[0] -= a[2] * b[1]
    np.multiply(a[2], b[0], out=out[1])
    out[1] -= a[0] * b[2]
    np.multiply(a[0], b[1], out=out[2])
    out[2] -= a[1] * b[0]
    return out


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Dot products of (3, N) columns, (N,)."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _momentum_block(chain: tuple[_Joint, ...], gravity: np.ndarray, armature: np.ndarray, q: np.ndarray,
                    dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """p = M q̇ and h = Cᵀq̇ − G for samples q, dq given as (n, N), returned as (n, N).

    World-frame spatial algebra about the world origin (linear part first, as pinocchio):
    joint i's motion axis S_i, body velocity v_i = v_λ(i) + S_i q̇_i, body momentum I_i v_i;
    subtree sums H_i of the momenta and of the gravity wrenches F_i. Then
    ``(M q̇)_i = S_iᵀ H_i`` (plus the armature), ``G_i = −S_iᵀ F_i`` and, since
    ``Cᵀq̇ = ∂T/∂q``, ``(Cᵀq̇)_i = −S_iᵀ (v_i ×* H_i)`` — O(n) per sample, every operation
    vectorised over the N samples. Rotations are stored by columns, (3 columns, 3, N).
    """
    n, count = q.shape
    eye = np.zeros((3, 3, count))
    eye[0, 0] = eye[1, 1] = eye[2, 2] = 1.0
    zero = np.zeros((3, count))
    rot, pos, lin, ang = [eye], [zero], [zero], [zero]
    axes, momenta, moments, masses = [], [], [], []
    for i, jt in enumerate(chain):
        parent = rot[jt.parent].reshape(3, 3 * count)
        base = (jt.rotation.T @ parent).reshape(3, 3, count)  # R_λ · R_placement
        origin = pos[jt.parent] + (jt.translation @ parent).reshape(3, count)
        axis = (jt.axis @ base.reshape(3, 3 * count)).reshape(3, count)
        if jt.revolute:
            k = np.array([[0.0, -jt.axis[2], jt.axis[1]], [jt.axis[2], 0.0, -jt.axis[0]],
                          [-jt.axis[1], jt.axis[0], 0.0]])
            flat = base.reshape(3, 3 * count)  # Rodrigues: R = B (I + sin θ K + (1 − cos θ) K²)
            r = base + (k.T @ flat).reshape(3, 3, count) * np.sin(q[i])
            r += ((k @ k).T @ flat).reshape(3, 3, count) * (1.0 - np.cos(q[i]))
            s_lin, s_ang = _cross(origin, axis), axis
        else:
            r = base
            origin = origin + axis * q[i]
            s_lin, s_ang = axis, zero
        w = ang[jt.parent] + s_ang * dq[i]
        v = lin[jt.parent] + s_lin * dq[i]
        rot.append(r)
        pos.append(origin)
        lin.append(v)
        ang.append(w)
        axes.append((s_lin, s_ang))
        com = origin + (jt.com @ r.reshape(3, 3 * count)).reshape(3, count)
        local = jt.inertia @ (r * w[None]).sum(axis=1)  # I_c Rᵀω
        linear = jt.mass * (v + _cross(w, com))
        momenta.append([linear, _cross(com, linear) + r[0] * local[0] + r[1] * local[1] + r[2] * local[2]])
        moments.append(jt.mass * com)
        masses.append(jt.mass)
    for i in range(n - 1, -1, -1):  # subtree sums (world frame, one origin: plain sums)
        parent = chain[i].parent
        if parent > 0:
            momenta[parent - 1][0] = momenta[parent - 1][0] + momenta[i][0]
            momenta[parent - 1][1] = momenta[parent - 1][1] + momenta[i][1]
            moments[parent - 1] = moments[parent - 1] + moments[i]
            masses[parent - 1] += masses[i]
    p, h = np.empty((n, count)), np.empty((n, count))
    for i in range(n):
        (s_lin, s_ang), (linear, angular) = axes[i], momenta[i]
        v, w = lin[i + 1], ang[i + 1]
        p[i] = _dot(s_lin, linear) + _dot(s_ang, angular) + armature[i] * dq[i]
        gravity_torque = s_lin.T @ (masses[i] * gravity) + _dot(s_ang, _cross(moments[i], np.broadcast_to(
            gravity[:, None], (3, count))))
        coriolis_t = -(_dot(s_lin, _cross(w, linear)) + _dot(s_ang, _cross(v, linear) + _cross(w, angular)))
        h[i] = coriolis_t + gravity_torque
    return p, h


@dataclass(frozen=True)
class RigidBodyModel:
    """A pinocchio model (armature included) plus per-joint friction, for the runtime.

    Attributes:
        joints: joint names, the model's order.
        model: pinocchio model of the identified joints.
        fv, fc, fo: (n,) viscous [N·m·s/rad], Coulomb [N·m] and offset [N·m] friction.
        coulomb_eps: velocity scale of the smooth Coulomb shape [rad/s].
        source: ``params:<file>``, ``nominal`` or ``truth``.
        others: the other friction terms of the table (``fs``, ``fcp``, ...): term -> (n,) values.
        stribeck_velocity: Stribeck velocity of ``fs`` [rad/s].
        nominal_gravity: the nominal model's :class:`~sysid.regressor.load.NominalGravity`, the load
            of load-dependent Coulomb friction (``fl`` in ``others``; the identified model's own
            gravity is not that load).
    """

    joints: tuple[str, ...]
    model: pin.Model
    fv: np.ndarray
    fc: np.ndarray
    fo: np.ndarray
    coulomb_eps: float = DEFAULT_COULOMB_EPS
    source: str = ""
    others: Mapping[str, np.ndarray] = field(default_factory=dict)
    stribeck_velocity: float = DEFAULT_STRIBECK_VELOCITY
    nominal_gravity: Any = field(default=None, repr=False, compare=False)
    data: pin.Data = field(init=False, repr=False, compare=False)
    law: FrictionLaw = field(init=False, repr=False, compare=False)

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
        values = {"fv": self.fv, "fc": self.fc, "fo": self.fo, **self.others}
        if any(TERM_BY_NAME[t].in_mass_matrix for t in values):
            raise InputError("RigidBodyModel: the armature belongs in model.armature, not in the friction terms")
        object.__setattr__(self, "law", FrictionLaw(values, self.coulomb_eps, self.stribeck_velocity,
                                                    self.nominal_gravity))

    def friction(self, dq: np.ndarray, q: np.ndarray | None = None) -> np.ndarray:
        """τ_f(q̇, q) [N·m], any leading shape (..., n); q [rad] is needed for load-dependent Coulomb."""
        return self.law.torque(dq, q=q)

    def momentum_terms(self, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Generalised momentum p = M(q)q̇ and h = Cᵀ(q, q̇)q̇ − G(q), each (n,), for one sample."""
        m, d = self.model, self.data
        mass = pin.crba(m, d, q)
        mass = np.triu(mass) + np.triu(mass, 1).T
        coriolis = pin.computeCoriolisMatrix(m, d, q, dq)
        gravity = pin.computeGeneralizedGravity(m, d, q)
        return mass @ dq, coriolis.T @ dq - gravity

    def momentum_terms_batch(self, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`momentum_terms` for many samples: p = M(q)q̇ and h = Cᵀq̇ − G, each (N, n).

        Args:
            q: (N, n) positions [rad]; dq: (N, n) velocities [rad/s].

        Vectorised over the samples with an O(n) world-frame recursion (see
        ``_momentum_block``) for models of revolute/prismatic joints — the same numbers as the
        per-sample pinocchio calls to rounding (relative 1e-14, a test pins it); other joint
        types fall back to those calls.
        """
        q = np.asarray(q, dtype=float)
        dq = np.asarray(dq, dtype=float)
        chain = _chain(self.model)
        p, h = np.empty_like(q), np.empty_like(q)
        if chain is None:
            for k in range(q.shape[0]):
                p[k], h[k] = self.momentum_terms(q[k], dq[k])
            return p, h
        gravity = np.array(self.model.gravity.linear, dtype=float)
        armature = np.array(self.model.armature, dtype=float)
        for start in range(0, q.shape[0], _BATCH):
            stop = min(start + _BATCH, q.shape[0])
            pb, hb = _momentum_block(chain, gravity, armature, q[start:stop].T, dq[start:stop].T)
            p[start:stop], h[start:stop] = pb.T, hb.T
        return p, h

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """G(q) [N·m] for one sample (n,)."""
        return pin.computeGeneralizedGravity(self.model, self.data, q).copy()

    def inverse_dynamics(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """M q̈ + C q̇ + G + τ_f [N·m] for one sample (n,)."""
        return pin.rnea(self.model, self.data, q, dq, ddq) + self.friction(dq, q)


def identified_dynamics(robot: RobotSpec, params) -> RigidBodyModel:
    """The identified dynamics for the robot's identified joints.

    Args:
        robot: the robot the parameters were fitted on (same identified joints).
        params: an :class:`~sysid.regressor.identified.IdentifiedModel`, or the path of a params.json.

    Raises:
        InputError: a missing or malformed params file.
        JointMismatchError: parameters fitted on other joints.
    """
    from sysid.regressor.identified import IdentifiedModel

    loaded = params if isinstance(params, IdentifiedModel) else IdentifiedModel.load(params)
    fr = loaded.friction_arrays()
    fm = loaded.friction_model()
    others = {t: fr[t] for t in TERMS if t not in ("fv", "fc", "fo") and not TERM_BY_NAME[t].in_mass_matrix
              and np.any(fr[t])}
    label = f"params:{params}" if not isinstance(params, IdentifiedModel) else "params"
    load = NominalGravity(robot.model) if any(TERM_BY_NAME[t].needs_gravity for t in others) else None
    return RigidBodyModel(robot.joints, loaded.pinocchio_model(robot), fr["fv"], fr["fc"], fr["fo"],
                          float(fm.coulomb_eps), label, others, fm.stribeck_velocity, load)


def nominal_dynamics(robot: RobotSpec) -> RigidBodyModel:
    """The nominal model (URDF inertias, motors file friction); only when asked for by name."""
    fv = np.array([f.viscous for f in robot.friction])
    fc = np.array([f.coulomb for f in robot.friction])
    fo = np.array([f.offset for f in robot.friction])
    fl = np.array([f.load_coulomb for f in robot.friction])
    others, load = ({"fl": fl}, NominalGravity(robot.model)) if np.any(fl) else ({}, None)
    return RigidBodyModel(robot.joints, robot.model.copy(), fv, fc, fo, DEFAULT_COULOMB_EPS, "nominal", others,
                          nominal_gravity=load)
