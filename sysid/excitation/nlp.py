"""One start of the excitation optimiser: the problem on the grid, solved by SLSQP from a given point.

The problem (see :mod:`sysid.excitation.optimize`) in the decision vector x (per joint
``[a_1..a_N, b_1..b_N, q0]``, joint-major)::

    min_x  F(A_n(x))      (smooth surrogate of log κ, :func:`sysid.excitation.callbacks.spectral_objective`)
    s.t.   position, velocity, acceleration within (1 − margin)·limits        (linear in x)
           |τ_nominal(q, q̇, q̈)| ≤ (1 − margin)·τ_max                           (compiled, exact Jacobian)
           soft-min clearance ≥ margin                                          (optional)

on the grid of :func:`sysid.excitation.optimize.optimization_grid`. The objective, its gradient,
the torques and their Jacobian come from the compiled kernels of
:mod:`sysid.excitation.compiled_criterion`. The limit rows of 8 consecutive grid samples enter
SLSQP as one soft-maximum row (:class:`_Blocks`): SLSQP's work per iteration grows with its
rows. Every iterate is recorded with its violation of every (per-sample) row; the best one
within the constraints is returned.

**Clearance by constraint generation.** The clearance costs ~100x the rest per evaluation
(distances and their gradients for every pair and sample), so a stage is first solved without
it; only when its result misses the clearance on the grid is the stage solved again with the
constraint, from that result shrunk until it keeps the clearance (the polish then keeps it).

**Stopping rule.** ``max_iter`` iterations or SLSQP's tolerance: the same result on every machine
and every run (one BLAS thread inside). The deadline only cuts a solve short (the caller warns
that the result then depends on the machine).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from sysid.excitation.clearance_constraint import ClearanceConstraint
from sysid.excitation.compiled_criterion import CompiledCriterion, objective_and_gradient
from sysid.model.robot import RobotSpec

__all__ = ["GridProblem", "StartResult", "solve_start"]

#: The unit of the clearance rows [m]: a 1 cm shortfall counts like a limit exceeded by its whole size.
_CLEARANCE_UNIT_M = 0.01
#: Grid samples per limit row of SLSQP's problem, and the sharpness of their soft maximum (see _Blocks).
_BLOCK = 8
_BETA = 400.0


@dataclass(frozen=True, eq=False)
class GridProblem:
    """Everything one start needs (built once, shared by the starts and the worker processes).

    Attributes:
        robot: the robot (identified joints in the series' order).
        kernels: the compiled criterion and torque kernels.
        bases: Bq, Bdq, Bddq on the grid, each (M, 2N + 1).
        weight: (M,) grid sample weights [1].
        lower, upper: (n, 4) bounds per joint on q [rad], q̇ [rad/s], q̈ [rad/s²], τ [N·m] after the margin
            (position: lower/upper; the others symmetric: lower = −upper).
        margin: the fraction of the limits kept free (the feasibility slack is a quarter of it).
        fixed_offsets: keep each joint's q0 at its starting value.
        clearance: the clearance constraint, or None.
    """

    robot: RobotSpec
    kernels: CompiledCriterion
    bases: tuple[np.ndarray, np.ndarray, np.ndarray]
    weight: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    margin: float
    fixed_offsets: bool = False
    clearance: ClearanceConstraint | None = None

    @property
    def n_coefficients(self) -> int:
        """2N + 1 per joint."""
        return self.bases[0].shape[1]

    @property
    def n_variables(self) -> int:
        """n·(2N + 1)."""
        return self.robot.dof * self.n_coefficients

    @property
    def n_grid(self) -> int:
        """M."""
        return self.bases[0].shape[0]

    def states(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q, q̇, q̈ on the grid, each (M, n), of a decision vector."""
        c = np.asarray(x, dtype=float).reshape(self.robot.dof, -1).T
        return tuple(b @ c for b in self.bases)  # type: ignore[return-value]

    @cached_property
    def limit_rows(self) -> tuple[np.ndarray, np.ndarray]:
        """The linear position/velocity/acceleration limits ``h − G·x ≥ 0`` (see :func:`_limit_rows`)."""
        return _limit_rows(self)

    def log_kappa(self, x: np.ndarray) -> float:
        """log κ of the grid's weighted, normalised base regressor (exact, not the surrogate)."""
        return objective_and_gradient(self.kernels, self.bases, self.weight, x, math.inf)[0]


@dataclass(frozen=True)
class StartResult:
    """What one start returns (picklable: worker processes send it back).

    Attributes:
        x: (n·(2N + 1),) the best recorded iterate within the constraints (the start itself if none).
        log_kappa: exact log κ on the grid at x.
        status: SLSQP's message of the last stage (``time limit reached`` when the deadline cut it).
        iterations: SLSQP iterations over all stages.
        feasible: whether x is within the constraints (up to a quarter of the margin).
        history: (surrogate objective, seconds since the optimisation started) per iteration.
    """

    x: np.ndarray
    log_kappa: float
    status: str
    iterations: int
    feasible: bool
    history: tuple[tuple[float, float], ...] = field(default=(), repr=False)


class _Blocks:
    """Soft maxima over blocks of consecutive grid samples: one SLSQP row per block instead of per sample.

    The limit rows come in runs of M (one joint, one quantity, one side, along the grid). Each run
    is cut into blocks of ``size`` samples and each block's rows ``c_r ≥ 0`` (c in units of the
    bound) become one row ``1 − LSE_β(1 − c_r) ≥ 0`` with
    ``LSE_β(u) = max u + (1/β) log Σ e^{β(u − max u)}``,
    an upper bound of the block's largest use of its bound, within ``log(size)/β`` (0.5 % of the
    bound for 8 samples and β = 400: a quarter of the default 2 % margin). SLSQP's work per
    iteration grows with its rows (measured ~6x faster for ever6), and the gradient stays exact:
    the softmax weights times the rows' gradients.
    """

    def __init__(self, m: int, size: int) -> None:
        self.m, self.size = m, size
        self.per_run = -(-m // size)

    def reduce(self, c: np.ndarray, jac: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Block rows (B,) and their Jacobian (B, n_x) from rows c (R,) and their Jacobian (R, n_x); R = runs·M."""
        runs = c.size // self.m
        starts = (np.arange(runs)[:, None] * self.m + np.arange(0, self.m, self.size)[None, :]).ravel()
        u = 1.0 - c
        top = np.maximum.reduceat(u, starts)
        block = np.repeat(np.arange(starts.size), np.diff(np.append(starts, c.size)))
        e = np.exp(_BETA * (u - top[block]))
        total = np.add.reduceat(e, starts)
        w = e / total[block]
        value = 1.0 - (top + np.log(total) / _BETA)
        return value, np.add.reduceat(w[:, None] * jac, starts, axis=0)


class _OutOfTime(Exception):
    """The deadline passed during a solve: the iterates recorded so far are used."""


def _limit_rows(problem: GridProblem) -> tuple[np.ndarray, np.ndarray]:
    """The linear limits as ``c = h − G·x ≥ 0`` in units of each bound (rows with a finite bound only).

    Returns G (rows, n·(2N + 1)) and h (rows,): per joint, q ≤ upper, −q ≤ −lower (scaled by the
    half range), ±q̇ and ±q̈ (scaled by their limits), joint-major, grid order inside.
    """
    n, n_c = problem.robot.dof, problem.n_coefficients
    rows, rhs = [], []
    half = 0.5 * (problem.upper[:, 0] - problem.lower[:, 0])
    for i in range(n):
        cols = slice(i * n_c, (i + 1) * n_c)
        for k, basis in enumerate(problem.bases):
            lo, hi = problem.lower[i, k], problem.upper[i, k]
            unit = half[i] if k == 0 else hi
            for sign, bound in ((1.0, hi), (-1.0, lo)):
                if not (np.isfinite(bound) and np.isfinite(unit) and unit > 0.0):
                    continue
                g = np.zeros((problem.n_grid, n * n_c))
                g[:, cols] = sign * basis / unit
                rows.append(g)
                rhs.append(np.full(problem.n_grid, sign * bound / unit))
    if not rows:
        return np.zeros((0, n * n_c)), np.zeros(0)
    return np.vstack(rows), np.concatenate(rhs)


def _stage(problem: GridProblem, x0: np.ndarray, sharpness: float, max_iter: int, with_clearance: bool,
           start: float, deadline: float, history: list) -> tuple[str, int]:
    """One SLSQP solve from x0; appends (objective, violation, x, time) of every iterate to history.

    Constraints ``c(x) ≥ 0`` in units of their bounds: the linear limits, the nominal torques
    ``1 ∓ τ/τ_max`` (rows with a finite limit) and, with ``with_clearance``, ``(s_k − margin)/1 cm``.
    The violation of an iterate is ``max(0, −min c)``, in those units.
    """
    from scipy.optimize import minimize

    n, n_c = problem.robot.dof, problem.n_coefficients
    bq, bdq, bddq = problem.bases
    g_lin, h_lin = problem.limit_rows
    tau_max = problem.upper[:, 3]
    torque_rows = np.isfinite(np.repeat(tau_max, problem.n_grid))  # joint-major (n·M,)
    scale = np.repeat(np.where(np.isfinite(tau_max), tau_max, 1.0), problem.n_grid)[torque_rows]
    free = np.ones(n * n_c, dtype=bool)
    if problem.fixed_offsets:
        free[np.arange(n) * n_c + (n_c - 1)] = False
    base_x = np.asarray(x0, dtype=float).copy()
    g_neg = -g_lin[:, free]
    caches: dict[str, tuple] = {}

    def full(z: np.ndarray) -> np.ndarray:
        x = base_x.copy()
        x[free] = z
        return x

    def cached(name: str, z: np.ndarray, fn):
        hit = caches.get(name)
        if hit is None or not np.array_equal(hit[0], z):
            if time.perf_counter() > deadline:
                raise _OutOfTime
            hit = caches[name] = (z.copy(), fn(full(z)))
        return hit[1]

    def objective(x: np.ndarray) -> tuple[float, np.ndarray]:
        return objective_and_gradient(problem.kernels, problem.bases, problem.weight, x, sharpness)

    def torque(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """τ/τ_max per limited row (R,) and its Jacobian (R, free)."""
        tau, jac = problem.kernels.torque(*problem.states(x))  # (M, n), (M, n, 3n)
        jq, jv, ja = jac[:, :, :n], jac[:, :, n:2 * n], jac[:, :, 2 * n:]
        d = (np.einsum("kij,kc->ikjc", jq, bq) + np.einsum("kij,kc->ikjc", jv, bdq)
             + np.einsum("kij,kc->ikjc", ja, bddq)).reshape(n * problem.n_grid, n * n_c)
        return tau.T.reshape(-1)[torque_rows] / scale, d[torque_rows][:, free] / scale[:, None]

    def clearance(x: np.ndarray) -> np.ndarray:
        """Rows (M,): the soft-min clearance above the margin, in 1 cm (values only: ~4x cheaper)."""
        return (problem.clearance.values(problem.robot, problem.states(x)[0]) - problem.clearance.margin) \
            / _CLEARANCE_UNIT_M

    def clearance_jacobian(x: np.ndarray) -> np.ndarray:
        """∂rows/∂x (M, free) from the distances' exact gradients (SLSQP asks at accepted points only)."""
        _, grad = problem.clearance.values_and_gradients(problem.robot, problem.states(x)[0])  # (M, n)
        jac = np.einsum("kj,kc->kjc", grad, bq).reshape(problem.n_grid, n * n_c)[:, free]
        return jac / _CLEARANCE_UNIT_M

    def values(z: np.ndarray) -> list[np.ndarray]:
        u = cached("tau", z, torque)[0]
        out = [h_lin - g_lin @ full(z), 1.0 - u, 1.0 + u]
        if with_clearance:
            out.append(cached("clear", z, clearance))
        return out

    def violation(z: np.ndarray) -> float:
        return max(0.0, -min(float(np.min(v, initial=np.inf)) for v in values(z)))

    def record(z: np.ndarray) -> None:
        history.append((cached("f", z, objective)[0], violation(z), full(z), time.perf_counter() - start))

    groups = _Blocks(problem.n_grid, _BLOCK)

    def limits(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        u, du = cached("tau", x[free], torque)
        parts = [groups.reduce(h_lin - g_lin @ x, g_neg), groups.reduce(1.0 - u, -du), groups.reduce(1.0 + u, du)]
        return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])

    constraints = [{"type": "ineq", "fun": lambda v: cached("lim", v, limits)[0],
                    "jac": lambda v: cached("lim", v, limits)[1]}]
    if with_clearance:
        constraints.append({"type": "ineq", "fun": lambda v: cached("clear", v, clearance),
                            "jac": lambda v: cached("clear_jac", v, clearance_jacobian)})
    z = base_x[free]
    try:
        record(z)
        result = minimize(lambda v: (cached("f", v, objective)[0], cached("f", v, objective)[1][free]), z,
                          jac=True, method="SLSQP", constraints=constraints, callback=record,
                          options={"maxiter": int(max_iter), "ftol": 1e-10})
        record(np.asarray(result.x, dtype=float))
    except _OutOfTime:
        return "time limit reached", max(len(history) - 1, 0)
    return str(result.message), int(result.nit)


def solve_start(problem: GridProblem, x0: np.ndarray, sharpness: float, max_iter: int, polish_sharpness: float,
                polish_iter: int, start: float, deadline: float) -> StartResult:
    """Optimise from x0: the surrogate for ``max_iter`` iterations, then a polish with a sharper one.

    Without a clearance constraint in the problem, or when the result keeps the clearance on the
    grid anyway, the clearance is never evaluated inside SLSQP (it costs ~100x the rest). When
    the unconstrained result misses it, the stage is solved again with the constraint, from that
    result shrunk towards its offsets until it keeps the clearance (constraint generation: the
    answer satisfies every constraint).

    Args:
        problem: the grid problem.
        x0: (n·(2N + 1),) starting point.
        sharpness: p of the main stage's surrogate.
        max_iter: SLSQP iterations of the main stage.
        polish_sharpness: p of the polish (``math.inf``: log κ itself); the polish keeps an iterate
            only when its exact κ is lower.
        polish_iter: SLSQP iterations of the polish (0: none).
        start: ``time.perf_counter()`` of the optimisation's start (times in the history).
        deadline: ``time.perf_counter()`` value at which a solve is cut short.
    """
    slack = 0.25 * problem.margin
    x0 = np.asarray(x0, dtype=float).copy()
    statuses, iterations, records = [], 0, []
    best_x, best_kappa = x0, problem.log_kappa(x0)
    feasible_any, constrained = False, False
    checks = problem.clearance is not None and problem.clearance.model.n_pairs > 0
    for p, iters in ((sharpness, max_iter), (polish_sharpness, polish_iter)):
        if iters < 1:
            continue
        history: list = []
        status, n_iter = _stage(problem, best_x, p, iters, constrained, start, deadline, history)
        candidate = _best(history, slack)
        if checks and not constrained and candidate is not None and not _keeps_clearance(problem, candidate):
            # constraint generation: solve the stage again with the clearance, from its result shrunk
            # towards the offsets until it keeps the clearance (SLSQP measured stuck from the colliding
            # result; the shrunk one is itself a safe candidate, recorded first)
            constrained, history = True, []
            status, more = _stage(problem, _shrunk_to_clearance(problem, candidate), p, iters, True, start, deadline,
                                  history)
            n_iter += more
            candidate = _best(history, slack)
        statuses.append(status)
        iterations += n_iter
        records += [(h[0], h[3]) for h in history]
        if candidate is not None:
            kappa = problem.log_kappa(candidate)
            if not feasible_any or kappa < best_kappa:
                best_x, best_kappa, feasible_any = candidate, kappa, True
        if status == "time limit reached":
            break
    return StartResult(best_x, float(best_kappa), statuses[-1] if statuses else "not run", iterations, feasible_any,
                       tuple(records))


def _best(history: list, slack: float) -> np.ndarray | None:
    """The recorded iterate with the lowest objective among those within the constraints (+ slack)."""
    feasible = [h for h in history if h[1] <= slack]
    return min(feasible, key=lambda h: h[0])[2] if feasible else None


def _keeps_clearance(problem: GridProblem, x: np.ndarray) -> bool:
    """Whether x keeps the clearance margin at every grid sample (soft minimum over the pairs)."""
    values = problem.clearance.values(problem.robot, problem.states(x)[0])
    return bool(np.min(values) >= problem.clearance.margin)


def _shrunk_to_clearance(problem: GridProblem, x: np.ndarray, steps: int = 20) -> np.ndarray:
    """x with its amplitudes scaled by 0.85 per step (offsets kept) until it keeps the clearance on the grid."""
    n_c = problem.n_coefficients
    amplitudes = np.ones(x.size, dtype=bool)
    amplitudes[np.arange(problem.robot.dof) * n_c + (n_c - 1)] = False
    out = np.asarray(x, dtype=float).copy()
    for _ in range(steps):
        if _keeps_clearance(problem, out):
            break
        out[amplitudes] *= 0.85
    return out
