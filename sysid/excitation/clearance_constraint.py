"""The optimiser's clearance constraint: a soft minimum of every checked pair's distance per grid sample.

For each sample k of the optimisation grid the constraint is ``s_k(x) ≥ margin`` with

    s_k = −(1/β) log Σ_p exp(−β d_p(q_k(x)))      (≤ min_p d_p, within log(P)/β)

so ``s_k ≥ margin`` guarantees every pair keeps the margin at that sample, with one smooth
constraint per sample instead of one per pair. The gradient is exact: ``∂s_k/∂q = Σ_p w_p
∂d_p/∂q`` (weights of :func:`sysid.collision.gradient.soft_min`, distance gradients from the
closest points and pinocchio's joint Jacobians, :class:`sysid.collision.gradient.ClearanceModel`),
chained to the coefficients by ``∂q_k/∂x = Bq[k]`` (q is linear in x). Only pairs whose weight
exceeds 1e-9 get a gradient: a pair 7 cm farther than the closest one weighs e^-21.

CasADi is passed in by the caller; nothing here imports it at module level.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from sysid.collision.gradient import ClearanceModel, soft_min
from sysid.errors import InputError
from sysid.excitation.callbacks import dense_callback
from sysid.model.robot import RobotSpec

__all__ = ["ClearanceConstraint", "DEFAULT_CLEARANCE_M", "clearance_callback"]

#: ``--clearance`` default [m]: the margin the optimiser keeps between checked pairs.
DEFAULT_CLEARANCE_M: float = 0.03


@dataclass(frozen=True, eq=False)
class ClearanceConstraint:
    """What the optimiser needs to keep a clearance.

    Attributes:
        model: the distance model of the robot's collision geometry.
        margin: clearance kept on the optimisation grid [m] (>= 0).
        beta: sharpness of the soft minimum [1/m] (> 0); 300 gives at most log(P)/300 ≈ 1.4 cm of
            conservatism for P = 72 equally close pairs, 2.3 mm for two.
    """

    model: ClearanceModel
    margin: float = DEFAULT_CLEARANCE_M
    beta: float = 300.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.margin) and self.margin >= 0.0):
            raise InputError(f"--clearance must be >= 0 m, got {self.margin!r}; pass e.g. --clearance 0.03")
        if not (np.isfinite(self.beta) and self.beta > 0.0):
            raise InputError(f"clearance beta must be > 0, got {self.beta!r}")

    def values(self, robot: RobotSpec, q: np.ndarray) -> np.ndarray:
        """Soft-min clearance (M,) [m] at identified-joint positions q (M, n)."""
        qf = robot.q_full(q)
        return np.array([soft_min(self.model.distances(x), self.beta)[0] for x in qf])

    def values_and_gradients(self, robot: RobotSpec, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Soft-min clearance (M,) [m] and its gradient (M, n) [m/rad] with respect to the identified joints."""
        full = robot.full_model
        cols = np.array([full.joints[full.getJointId(j)].idx_v for j in robot.joints], dtype=int)
        qf = robot.q_full(q)
        s, grad = np.empty(len(q)), np.zeros((len(q), robot.dof))
        for k, x in enumerate(qf):
            d = self.model.distances(x)
            s[k], w = soft_min(d, self.beta)
            which = np.flatnonzero(w > 1e-9)
            _, g = self.model.gradients(x, which, d)  # the closest points of this very query
            grad[k] = (w[which] @ g[which])[cols]
        return s, grad


def clearance_callback(ca: Any, robot: RobotSpec, constraint: ClearanceConstraint, bq: np.ndarray) -> Any:
    """The constraint as a CasADi Callback ``x (n(2N+1),) -> s (M,)`` with its exact Jacobian.

    Args:
        ca: the casadi module.
        robot: the robot (identified joints in the series' order).
        constraint: model, margin, β.
        bq: (M, 2N + 1) position basis of the grid (:func:`sysid.excitation.window.trajectory_basis`).

    x is joint-major (entry ``i·(2N+1) + c`` is coefficient c of joint i), as in the optimiser.
    """
    bq = np.asarray(bq, dtype=float)
    m, n_c = bq.shape
    n = robot.dof

    def positions(xv: Any) -> np.ndarray:
        return bq @ np.array(xv).reshape(n, n_c).T  # (M, n)

    cache: dict[str, Any] = {"x": None}

    def evaluate(xv: Any) -> tuple[np.ndarray, np.ndarray]:
        """Values and gradients at x, once per x: IPOPT asks for g(x) and then its Jacobian at the same x."""
        xv = np.asarray(xv, dtype=float).ravel()
        if cache["x"] is None or not np.array_equal(cache["x"], xv):
            cache["x"], cache["out"] = xv.copy(), constraint.values_and_gradients(robot, positions(xv))
        return cache["out"]

    def jacobian(xv: Any) -> np.ndarray:
        grad = evaluate(xv)[1]  # (M, n)
        return np.einsum("kj,kc->kjc", grad, bq).reshape(m, n * n_c)

    return dense_callback(ca, "clearance", n * n_c, m, lambda xv: evaluate(xv)[0], jacobian)
