"""Differential inverse kinematics (seed 001, eq. 2.6–2.12) with damping and joint limits.

Eq. 2.12 of the report, ``θ_next = θ + J_P⁻¹(θ) ṗ dt``, needs an inverse that a 3 × 4
position Jacobian does not have, and breaks down where J_P loses rank (arm stretched, axes
aligned). Here the inverse is the damped least-squares pseudo-inverse::

    J⁺_λ = J_Pᵀ (J_P J_Pᵀ + λ² I)⁻¹,     λ² = λ_max² (1 − (σ_min/ε)²) if σ_min < ε else 0

(minimum-norm joint step away from singularities, a bounded one near them; σ_min is the
smallest singular value of J_P). Joint limits are handled by an active set: a joint whose
step would cross its limit is stopped at the limit, its column leaves J_P, and the rest of
the task is solved by the other joints.

:func:`solve_ik` iterates the same step to a fixed target (Newton's method on
``p(q) = target``) from several starts, and raises :class:`UnreachableTargetError` — one
line, with the distance that remains — when no start gets within tolerance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sysid.errors import InputError, UnreachableTargetError
from sysid.kinematics.chain import ArmChain, end_effector_position
from sysid.kinematics.jacobian import position_jacobian

__all__ = ["IKSettings", "IKResult", "dls_step", "differential_ik_step", "solve_ik"]


@dataclass(frozen=True)
class IKSettings:
    """Numerical settings of the differential IK.

    Attributes:
        damping: λ_max, largest damping of the least-squares inverse [m], >= 0.
        singular_threshold: ε, smallest singular value of J_P below which damping starts
            [m/rad], > 0.
        tolerance_m: position error at which :func:`solve_ik` stops [m], > 0.
        max_iterations: iterations per start of :func:`solve_ik`, >= 1.
        max_step_rad: largest joint step per iteration of :func:`solve_ik` [rad], > 0.
        restarts: extra random starts of :func:`solve_ik` (>= 0), drawn from ``seed``.
        seed: seed of the random starts (non-negative int).

    Raises:
        InputError: a value out of its range.
    """

    damping: float = 0.01
    singular_threshold: float = 0.02
    tolerance_m: float = 1e-6
    max_iterations: int = 200
    max_step_rad: float = 0.25
    restarts: int = 12
    seed: int = 0

    def __post_init__(self) -> None:
        checks = (
            ("damping", self.damping >= 0.0), ("singular_threshold", self.singular_threshold > 0.0),
            ("tolerance_m", self.tolerance_m > 0.0), ("max_step_rad", self.max_step_rad > 0.0),
        )
        for name, ok in checks:
            value = getattr(self, name)
            if not (math.isfinite(value) and ok):
                raise InputError(f"IK setting {name}: expected a finite value in range, got {value!r}")
        for name, low in (("max_iterations", 1), ("restarts", 0), ("seed", 0)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
                raise InputError(f"IK setting {name}: expected an integer >= {low}, got {value!r}")


@dataclass(frozen=True, eq=False)
class IKResult:
    """Outcome of :func:`solve_ik`.

    Attributes:
        q: (n,) joint angles [rad], within the limits.
        position: (3,) tool position at q [m], global frame.
        error_m: distance from the target [m].
        iterations: iterations used by the successful start.
        converged: whether ``error_m <= tolerance_m``.
    """

    q: np.ndarray
    position: np.ndarray
    error_m: float
    iterations: int
    converged: bool

    def __post_init__(self) -> None:
        if not (np.isfinite(self.q).all() and math.isfinite(self.error_m) and self.error_m >= 0.0):
            raise InputError(f"IK result: non-finite joint angles or error {self.error_m!r}")


def _damped_pinv(jp: np.ndarray, settings: IKSettings) -> np.ndarray:
    """(n, 3) damped least-squares inverse of a (3, n) J_P."""
    if jp.shape[1] == 0:
        return np.zeros((0, jp.shape[0]))
    sigma = np.linalg.svd(jp, compute_uv=False)
    s_min = float(sigma[-1]) if sigma.size == jp.shape[0] else 0.0  # fewer columns than rows: rank-deficient
    eps = settings.singular_threshold
    lam2 = settings.damping**2 * (1.0 - (s_min / eps) ** 2) if s_min < eps else 0.0
    return jp.T @ np.linalg.solve(jp @ jp.T + lam2 * np.eye(jp.shape[0]), np.eye(jp.shape[0]))


def dls_step(chain: ArmChain, q: np.ndarray, dp: np.ndarray, settings: IKSettings | None = None) -> np.ndarray:
    """The joint step that moves the tool by ``dp``: damped least squares, joint limits kept.

    Args:
        chain: the arm.
        q: (n,) current joint angles [rad], within the limits.
        dp: (3,) wanted tool displacement [m], global frame.
        settings: damping; defaults when None.

    Returns:
        (n,) joint step [rad]; ``q + step`` stays within the limits.
    """
    settings = settings or IKSettings()
    q = chain.clip(chain.check_q(q))
    jp = position_jacobian(chain, q)
    free = np.ones(chain.dof, dtype=bool)
    pinned = np.zeros(chain.dof)
    task = np.asarray(dp, dtype=float).reshape(3)
    step = np.zeros(chain.dof)
    for _ in range(chain.dof + 1):
        step = pinned.copy()
        step[free] = _damped_pinv(jp[:, free], settings) @ task
        target = q + step
        over = free & ((target > chain.upper) | (target < chain.lower))
        if not over.any():
            break
        pinned[over] = np.clip(target[over], chain.lower[over], chain.upper[over]) - q[over]
        task = task - jp[:, over] @ pinned[over]
        free &= ~over
    return np.clip(q + step, chain.lower, chain.upper) - q


def differential_ik_step(
    chain: ArmChain, q: np.ndarray, p_dot: np.ndarray, dt: float, settings: IKSettings | None = None,
    correction: np.ndarray | None = None,
) -> np.ndarray:
    """Eq. 2.12: ``θ_next = θ + J_P⁺(θ) (ṗ + c) dt`` with the damped inverse and joint limits.

    Args:
        chain: the arm.
        q: (n,) joint angles θ − θ_initial [rad].
        p_dot: (3,) wanted tool velocity ṗ [m/s] (e.g. from :func:`~sysid.kinematics.minjerk_step`).
        dt: step [s], > 0.
        settings: damping; defaults when None.
        correction: (3,) extra velocity c [m/s] that pulls the drift back, e.g.
            ``k·(p_desired − p(θ))`` (closed-loop IK); None for the report's open-loop step.

    Returns:
        (n,) θ_next [rad], within the limits.
    """
    if not (math.isfinite(dt) and dt > 0.0):
        raise InputError(f"differential IK: expected a step dt > 0 s, got {dt!r}")
    v = np.asarray(p_dot, dtype=float).reshape(3)
    if correction is not None:
        v = v + np.asarray(correction, dtype=float).reshape(3)
    q = chain.clip(chain.check_q(q))
    return q + dls_step(chain, q, v * dt, settings)


def _fmt(p: np.ndarray) -> str:
    return "(" + ", ".join(f"{v:.3f}" for v in p) + ")"


def _descend(chain: ArmChain, target: np.ndarray, q: np.ndarray, settings: IKSettings) -> tuple[np.ndarray, float, int]:
    err = float("inf")
    for it in range(1, settings.max_iterations + 1):
        e = target - end_effector_position(chain, q)
        err = float(np.linalg.norm(e))
        if err <= settings.tolerance_m:
            return q, err, it - 1
        step = dls_step(chain, q, e, settings)
        norm = float(np.linalg.norm(step))
        if norm > settings.max_step_rad:
            step *= settings.max_step_rad / norm
        if norm < 1e-14:
            break  # stuck at limits: no joint can reduce the error
        q = q + step
    err = float(np.linalg.norm(target - end_effector_position(chain, q)))
    return q, err, settings.max_iterations


def solve_ik(
    chain: ArmChain, target: np.ndarray, q_init: np.ndarray | None = None, settings: IKSettings | None = None,
) -> IKResult:
    """Joint angles within the limits that put the tool at ``target``.

    Starts from ``q_init`` (then the middle of the ranges, then seeded random poses) and
    iterates the damped least-squares step until the error is below the tolerance; the
    first start that converges wins, so the answer stays near ``q_init`` when it can.

    Args:
        chain: the arm.
        target: (3,) tool position [m], global frame.
        q_init: (n,) first start [rad] (clipped to the limits); the middle of the ranges when None.
        settings: tolerance, damping, iterations, restarts.

    Returns:
        The converged :class:`IKResult`.

    Raises:
        UnreachableTargetError: the target is farther from the shoulder than the arm is long,
            nearer than it folds, or no start reaches it within the joint limits.
        InputError: a target that is not 3 finite numbers.
    """
    settings = settings or IKSettings()
    target = np.asarray(target, dtype=float).reshape(-1)
    if target.shape != (3,) or not np.isfinite(target).all():
        raise InputError(f"IK target: expected 3 finite coordinates X Y Z [m], got {target.tolist()}")
    r_min, r_max = chain.reach_bounds
    dist = float(np.linalg.norm(target - chain.shoulder))
    if dist > r_max + settings.tolerance_m or dist < r_min - settings.tolerance_m:
        raise UnreachableTargetError(
            f"target {_fmt(target)} m is out of reach of the {chain.name} arm: it is {dist:.3f} m from the shoulder "
            f"{_fmt(chain.shoulder)} m, the arm reaches {r_min:.3f}..{r_max:.3f} m; choose a target in that shell"
        )
    rng = np.random.default_rng(settings.seed)
    starts = [chain.middle() if q_init is None else chain.clip(chain.check_q(q_init)), chain.middle()]
    starts += [rng.uniform(chain.lower, chain.upper) for _ in range(settings.restarts)]
    best: tuple[np.ndarray, float, int] | None = None
    for start in starts:
        q, err, iters = _descend(chain, target, np.array(start, dtype=float), settings)
        if best is None or err < best[1]:
            best = (q, err, iters)
        if err <= settings.tolerance_m:
            break
    assert best is not None
    q, err, iters = best
    if err > settings.tolerance_m:
        raise UnreachableTargetError(
            f"target {_fmt(target)} m is out of reach of the {chain.name} arm within its joint limits: the closest "
            f"pose found is {1e3 * err:.1f} mm away; choose a target nearer the shoulder {_fmt(chain.shoulder)} m"
        )
    return IKResult(q=q, position=end_effector_position(chain, q), error_m=err, iterations=iters, converged=True)
