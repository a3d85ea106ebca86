"""A CasADi-symbolic joint torque regressor of the reduced pinocchio model.

``pinocchio.casadi`` is not part of the pip wheel, so sysid builds the regressor of eq. 4
itself, as CasADi ``SX`` expressions, from what the numeric pinocchio model exposes:
``model.parents``, ``model.jointPlacements`` and each joint's type and axis. It supports the
joints sysid accepts (see :mod:`sysid.model.urdf`): revolute and prismatic one-DOF joints,
axis-aligned (``RX``...) or not (``RevoluteUnaligned``...), on a kinematic tree.

The construction is the recursive Newton–Euler algorithm written for parameters instead of
torques (Atkeson, An and Hollerbach 1986). In each joint frame, with spatial velocity
``v = (v, ω)`` and spatial acceleration ``a = (a, α)`` (pinocchio's linear-first order,
gravity entering as a base acceleration ``-g``), the wrench a body needs is linear in its ten
parameters ``π = [m, h (= m·c), Ixx, Ixy, Iyy, Ixz, Iyz, Izz]`` (inertia about the joint
origin)::

    f = m·(a + ω×v) + ([α]× + [ω]×[ω]×)·h
    n = -[a + ω×v]×·h + (L(α) + [ω]×·L(ω))·I,      L(w)·I := I_3x3 · w

Joint j's torque is the projection on its motion subspace ``S_j`` of the wrenches of every
body in its subtree, carried to frame j. The inertial block therefore equals pinocchio's
``computeJointTorqueRegressor`` (a test checks it to 1e-10); the friction/motor columns are
those of :class:`sysid.regressor.FrictionModel` (with ``tanh`` for the smooth Coulomb shape).

CasADi is imported lazily, when an expression is first built.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from sysid.errors import InputError, ModelError
from sysid.model.robot import RobotSpec
from sysid.regressor.friction import TERM_BY_NAME, FrictionModel, JointSamples
from sysid.regressor.regressor import Regressor

if TYPE_CHECKING:  # pragma: no cover
    import casadi

__all__ = ["SymbolicRegressor", "JointKinematics"]

_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


@dataclass(frozen=True)
class JointKinematics:
    """What the symbolic model needs of one joint of the reduced model.

    Attributes:
        name: joint name.
        parent: index of the parent joint in the reduced model (0 is the fixed base).
        rotation: (3, 3) orientation of the joint frame at q = 0 in the parent's frame.
        translation: (3,) origin of the joint frame at q = 0 in the parent's frame [m].
        axis: (3,) unit joint axis in the joint frame.
        revolute: True for a revolute joint, False for a prismatic one.
    """

    name: str
    parent: int
    rotation: np.ndarray
    translation: np.ndarray
    axis: np.ndarray
    revolute: bool

    def __post_init__(self) -> None:
        if self.rotation.shape != (3, 3) or self.translation.shape != (3,) or self.axis.shape != (3,):
            raise ModelError(f"joint {self.name!r}: placement must be (3, 3) and (3,), axis (3,)")
        if abs(float(np.linalg.norm(self.axis)) - 1.0) > 1e-9:
            raise ModelError(f"joint {self.name!r}: axis must be a unit vector, got {self.axis.tolist()}")


def _joint_kinematics(robot: RobotSpec) -> tuple[JointKinematics, ...]:
    model = robot.model
    out = []
    for j in range(1, model.njoints):
        jmodel = model.joints[j]
        kind = jmodel.shortname()
        if kind in ("JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"):
            axis = np.array(jmodel.extract().axis, dtype=float)
            revolute = kind.startswith("JointModelRevolute")
        elif kind[:-1] in ("JointModelR", "JointModelP") and kind[-1] in _AXES:
            axis = np.array(_AXES[kind[-1]])
            revolute = kind[-2] == "R"
        else:
            raise ModelError(
                f"robot {robot.name!r}: joint {model.names[j]!r} is a {kind}; the symbolic regressor supports "
                "revolute and prismatic 1-DOF joints only; make it revolute/prismatic or lock it (--lock)"
            )
        placement = model.jointPlacements[j]
        out.append(JointKinematics(model.names[j], int(model.parents[j]), np.array(placement.rotation),
                                   np.array(placement.translation), axis / np.linalg.norm(axis), revolute))
    return tuple(out)


def _skew(ca: Any, w: Any) -> Any:
    return ca.vertcat(ca.horzcat(0, -w[2], w[1]), ca.horzcat(w[2], 0, -w[0]), ca.horzcat(-w[1], w[0], 0))


def _inertia_map(ca: Any, w: Any) -> Any:
    """L(w) with ``L(w) @ [Ixx, Ixy, Iyy, Ixz, Iyz, Izz] == I @ w``, shape (3, 6)."""
    return ca.vertcat(ca.horzcat(w[0], w[1], 0, w[2], 0, 0),
                      ca.horzcat(0, w[0], w[1], 0, w[2], 0),
                      ca.horzcat(0, 0, 0, w[0], w[1], w[2]))


def _body_regressor(ca: Any, v: Any, w: Any, a: Any, alpha: Any) -> Any:
    """The (6, 10) matrix A with wrench ``(f, n) = A @ π`` of a body in motion (v, ω, a, α)."""
    acc = a + ca.cross(w, v)
    sw = _skew(ca, w)
    top = ca.horzcat(acc, _skew(ca, alpha) + sw @ sw, ca.SX.zeros(3, 6))
    bottom = ca.horzcat(ca.SX.zeros(3, 1), -_skew(ca, acc), _inertia_map(ca, alpha) + sw @ _inertia_map(ca, w))
    return ca.vertcat(top, bottom)


def _rotation(ca: Any, axis: np.ndarray, angle: Any) -> Any:
    """Rodrigues' rotation about a constant unit axis by a symbolic angle [rad], (3, 3)."""
    k = ca.DM(np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]]))
    return ca.DM.eye(3) + ca.sin(angle) * k + (1 - ca.cos(angle)) * (k @ k)


@dataclass(frozen=True)
class SymbolicRegressor:
    """The regressor of :class:`sysid.regressor.Regressor` as CasADi expressions.

    Same columns, same order, same friction terms as the numeric regressor built from the
    same robot and friction model.

    Attributes:
        robot: the robot (its reduced model is used).
        friction: friction/motor terms per joint; defaults to viscous + Coulomb everywhere.
    """

    robot: RobotSpec
    friction: FrictionModel | None = None
    joints: tuple[JointKinematics, ...] = field(init=False, repr=False)
    numeric: Regressor = field(init=False, repr=False)

    def __post_init__(self) -> None:
        numeric = Regressor(self.robot, self.friction)
        object.__setattr__(self, "friction", numeric.friction)
        object.__setattr__(self, "numeric", numeric)
        object.__setattr__(self, "joints", _joint_kinematics(self.robot))

    @property
    def n_joints(self) -> int:
        """Number of identified joints n."""
        return self.robot.dof

    @property
    def n_params(self) -> int:
        """Number of standard parameters p."""
        return self.numeric.n_params

    def inertial(self, q: Any, dq: Any, ddq: Any) -> Any:
        """The rigid-body block of the regressor for one sample.

        Args:
            q, dq, ddq: (n, 1) CasADi SX/MX column vectors [rad, rad/s, rad/s²] (or m, m/s, m/s²
                for prismatic joints).

        Returns:
            (n, 10·n) SX: joint torques [N·m] = this @ the inertial parameters.
        """
        import casadi as ca

        n = self.n_joints
        for name, value in (("q", q), ("dq", dq), ("ddq", ddq)):
            if value.shape != (n, 1):
                raise InputError(f"symbolic {name} must be a ({n}, 1) column, got {value.shape}")
        gravity = np.array(self.robot.model.gravity.linear, dtype=float)
        zero = ca.SX.zeros(3, 1)
        lin_v, ang_v = [zero], [zero]
        lin_a, ang_a = [ca.SX(-gravity)], [zero]
        rot, pos = [None], [None]
        for i, jk in enumerate(self.joints, start=1):
            u = ca.DM(jk.axis)
            r_joint = _rotation(ca, jk.axis, q[i - 1]) if jk.revolute else ca.DM.eye(3)
            p_joint = ca.DM.zeros(3, 1) if jk.revolute else u * q[i - 1]
            r = ca.DM(jk.rotation) @ r_joint  # child orientation in the parent frame
            p = ca.DM(jk.translation) + ca.DM(jk.rotation) @ p_joint
            lam = jk.parent
            # motion transform parent -> child: ω_c = Rᵀω, v_c = Rᵀ(v + ω×p)
            w = r.T @ ang_v[lam]
            v = r.T @ (lin_v[lam] + ca.cross(ang_v[lam], p))
            alpha = r.T @ ang_a[lam]
            acc = r.T @ (lin_a[lam] + ca.cross(ang_a[lam], p))
            s_lin, s_ang = (zero, u) if jk.revolute else (u, zero)
            # a_i = X a_λ + S ddq + v_i × (S dq)
            vj_lin, vj_ang = s_lin * dq[i - 1], s_ang * dq[i - 1]
            w_new = w + vj_ang
            v_new = v + vj_lin
            acc = acc + s_lin * ddq[i - 1] + ca.cross(w_new, vj_lin) + ca.cross(v_new, vj_ang)
            alpha = alpha + s_ang * ddq[i - 1] + ca.cross(w_new, vj_ang)
            lin_v.append(v_new)
            ang_v.append(w_new)
            lin_a.append(acc)
            ang_a.append(alpha)
            rot.append(r)
            pos.append(p)
        rows = [[ca.SX.zeros(1, 10) for _ in range(n)] for _ in range(n)]
        for i in range(1, n + 1):
            block = _body_regressor(ca, lin_v[i], ang_v[i], lin_a[i], ang_a[i])  # (6, 10) in frame i
            j = i
            while j > 0:
                jk = self.joints[j - 1]
                u = ca.DM(jk.axis).T
                rows[j - 1][i - 1] = u @ (block[3:6, :] if jk.revolute else block[0:3, :])
                # force transform child j -> parent: f_p = R f, n_p = R n + p × (R f)
                f_p = rot[j] @ block[0:3, :]
                n_p = rot[j] @ block[3:6, :] + _skew(ca, pos[j]) @ f_p
                block = ca.vertcat(f_p, n_p)
                j = jk.parent
        return ca.vertcat(*[ca.horzcat(*row) for row in rows])

    def gravity(self, q: Any) -> Any:
        """The nominal model's gravity torque g(q) [N·m], (n, 1) SX: the inertial block at rest times
        the nominal inertial parameters (the load of load-dependent Coulomb friction)."""
        import casadi as ca

        zero = ca.SX.zeros(self.n_joints, 1)
        return self.inertial(q, zero, zero) @ ca.DM(self.numeric.nominal()[: self.numeric.n_inertial])

    def friction_columns(self, q: Any, dq: Any, ddq: Any) -> Any:
        """The friction/motor block for one sample, (n, n_f) SX (see :class:`FrictionModel`)."""
        import casadi as ca

        n = self.n_joints
        g = self.gravity(q) if self.friction.needs_gravity else None
        cols = []
        for i, terms in enumerate(self.friction.terms):
            for term in terms:
                col = ca.SX.zeros(n, 1)
                x = JointSamples(dq[i], ddq[i], None if g is None else g[i])
                col[i] = TERM_BY_NAME[term].column(ca, x, self.friction)
                cols.append(col)
        return ca.horzcat(*cols) if cols else ca.SX.zeros(n, 0)

    def function(self, columns: np.ndarray | None = None) -> casadi.Function:
        """A CasADi Function ``Y(q, dq, ddq) -> (n, p)`` for one sample (SX inside).

        Args:
            columns: optional (k,) indices of the columns to keep (e.g. the base columns).
        """
        import casadi as ca

        n = self.n_joints
        q, dq, ddq = (ca.SX.sym(s, n) for s in ("q", "dq", "ddq"))
        y = ca.horzcat(self.inertial(q, dq, ddq), self.friction_columns(q, dq, ddq))
        if columns is not None:
            y = y[:, [int(c) for c in np.asarray(columns)]]
        return ca.Function("Y", [q, dq, ddq], [y], ["q", "dq", "ddq"], ["Y"])

    def torque_function(self, phi: np.ndarray | None = None) -> casadi.Function:
        """A CasADi Function ``tau(q, dq, ddq) -> (n, 1)`` [N·m]: ``Y·phi`` plus the known armature torque.

        Args:
            phi: (p,) standard parameters; the nominal ones when None.
        """
        import casadi as ca

        phi = self.numeric.nominal() if phi is None else np.asarray(phi, dtype=float)
        if phi.shape != (self.n_params,):
            raise InputError(f"phi must have shape ({self.n_params},), got {phi.shape}")
        n = self.n_joints
        q, dq, ddq = (ca.SX.sym(s, n) for s in ("q", "dq", "ddq"))
        y = ca.horzcat(self.inertial(q, dq, ddq), self.friction_columns(q, dq, ddq))
        tau = y @ ca.DM(phi) + ca.DM(self.numeric.armature_known()) * ddq
        return ca.Function("tau", [q, dq, ddq], [tau], ["q", "dq", "ddq"], ["tau"])

    def matrix(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """Evaluate the symbolic regressor numerically (for checks), like :meth:`Regressor.matrix`.

        Args:
            q, dq, ddq: (N, n) positions [rad], velocities [rad/s], accelerations [rad/s²].

        Returns:
            (N, n, p).
        """
        n = self.n_joints
        arrays = [np.atleast_2d(np.asarray(a, dtype=float)) for a in (q, dq, ddq)]
        if any(a.ndim != 2 or a.shape[1] != n for a in arrays) or len({a.shape for a in arrays}) != 1:
            raise InputError(f"q, dq, ddq must all have shape (N, {n}), got {[a.shape for a in arrays]}")
        fun = self.function().map(arrays[0].shape[0])
        y = np.array(fun(arrays[0].T, arrays[1].T, arrays[2].T))  # (n, N·p)
        return y.reshape(n, arrays[0].shape[0], self.n_params).transpose(1, 0, 2)
