"""The bounded least-squares problem of eq. 7, solved with CasADi's conic interface.

In normal-equation form, with ``A = Σ YᵀY`` and ``b = Σ Yᵀτ``::

    min_φ  ½ φᵀ (A + λ R) φ − (b + λ R φ₀)ᵀ φ     s.t.  lower ≤ φ ≤ upper

``R`` regularises only the directions the data cannot see (the null space of the
standard→base map, in parameter-scaled coordinates), pulling them toward the nominal φ₀; the
identifiable combinations are untouched. Variables are scaled by a per-parameter scale
before solving, so the solvers see a well-conditioned problem.

Every solution is verified: the KKT stationarity residual ``‖Hx + g + λ_x‖∞`` relative to
``‖g‖∞`` and the bound violation are checked against the solver's own tolerance (first-order
solvers such as OSQP are looser than active-set ones), and a failed check raises
:class:`SolverError` rather than returning an unverified answer. A solver that reports anything
but success (qpOASES' "Maximum number of working set recalculations", an iteration limit) is
never accepted silently: :func:`solve_verified` re-solves with a second solver and keeps the
better verified answer under a named warning, or raises. A minimiser beyond
:data:`UNBOUNDED_FACTOR` × its parameter scale is an unbounded direction, never a result.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field, replace

import numpy as np

from sysid.errors import InputError, SolverError
from sysid.quiet import captured_fds

__all__ = ["QPProblem", "QPSolution", "SOLVERS", "UNBOUNDED_FACTOR", "solve_qp", "solve_verified", "solve_bvls",
           "solve_inside_bounds", "active_bounds", "box_minimiser"]

#: A solution with |x_i| above this many times parameter i's scale is reported unbounded.
UNBOUNDED_FACTOR: float = 1e6

#: Solver name -> (CasADi plugin options, relative KKT tolerance the solution must meet).
SOLVERS: dict[str, tuple[dict, float]] = {
    "qpoases": ({"printLevel": "none", "error_on_fail": False}, 1e-7),
    "osqp": ({"osqp": {"verbose": False, "eps_abs": 1e-10, "eps_rel": 1e-10, "max_iter": 200000,
                        "polish": True}, "error_on_fail": False}, 1e-4),
    "proxqp": ({"proxqp": {"eps_abs": 1e-10, "max_iter": 100000}, "error_on_fail": False}, 1e-5),
    "daqp": ({"error_on_fail": False}, 1e-7),
    "highs": ({"highs": {"output_flag": False}, "error_on_fail": False}, 1e-6),
}


@dataclass(frozen=True)
class QPProblem:
    """``min ½ xᵀHx + gᵀx`` subject to ``lower ≤ x ≤ upper`` (x of size p).

    Attributes:
        H: (p, p) symmetric positive semi-definite Hessian.
        g: (p,) linear term.
        lower: (p,) lower bounds (-inf allowed).
        upper: (p,) upper bounds (+inf allowed).
        scale: (p,) positive variable scales (x = scale · y is solved for y).
    """

    H: np.ndarray
    g: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    scale: np.ndarray = field(default=None)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        p = len(self.g)
        if self.H.shape != (p, p) or self.lower.shape != (p,) or self.upper.shape != (p,):
            raise InputError(f"QP shapes: H {self.H.shape}, g {self.g.shape}, bounds {self.lower.shape}")
        if not (np.all(np.isfinite(self.H)) and np.all(np.isfinite(self.g))):
            raise InputError("QP data holds NaN or inf (an overflow); check the dataset for non-finite samples, and "
                             "--prior and the --bounds file for huge values")
        if np.any(self.lower > self.upper):
            i = int(np.flatnonzero(self.lower > self.upper)[0])
            raise SolverError(f"infeasible bounds: parameter {i} has lower {self.lower[i]:g} > upper {self.upper[i]:g}")
        if self.scale is None:
            object.__setattr__(self, "scale", np.ones(p))
        elif np.any(~(np.asarray(self.scale) > 0)):
            raise InputError("QP variable scales must be positive")

    def objective(self, x: np.ndarray) -> float:
        """½ xᵀHx + gᵀx."""
        return float(0.5 * x @ self.H @ x + self.g @ x)


@dataclass(frozen=True)
class QPSolution:
    """A verified QP solution.

    Attributes:
        x: (p,) the minimiser.
        lam: (p,) bound multipliers (> 0 at an active upper bound, < 0 at an active lower one),
            recomputed from the gradient at the solution (first-order solvers' own are inexact).
        solver: the solver's name.
        status: the solver's own status text.
        kkt_residual: ‖Hx + g + lam‖∞ / max(1, ‖g‖∞) in scaled variables.
        bound_violation: largest bound violation in scaled variables.
        objective: the objective value.
        success: whether the solver itself reported success (False: only the KKT check vouches).
        warning: a named warning when the answer is accepted despite the solver's status.
    """

    x: np.ndarray
    lam: np.ndarray
    solver: str
    status: str
    kkt_residual: float
    bound_violation: float
    objective: float
    success: bool = True
    warning: str | None = None


def _scaled(problem: QPProblem) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    s = problem.scale
    h = problem.H * np.outer(s, s)
    h = 0.5 * (h + h.T)
    return h, problem.g * s, problem.lower / s, problem.upper / s


@functools.lru_cache(maxsize=16)
def _conic(solver: str, p: int, sparsity: tuple[tuple[int, ...], tuple[int, ...]] | None):
    """A CasADi conic solver for p variables, built once per process (building it costs as much as
    a solve: 3 ms of 7 for p = 70 with qpOASES). A conic call keeps no state between calls, so a
    reused solver returns the same bits as a new one (a test checks it)."""
    import casadi as ca

    options, _ = SOLVERS[solver]
    hs = ca.Sparsity.dense(p, p) if sparsity is None else ca.Sparsity.triplet(p, p, list(sparsity[0]), list(sparsity[1]))
    with captured_fds(1, 2):
        return ca.conic("sysid_qp", solver, {"h": hs}, dict(options))


def solve_qp(problem: QPProblem, solver: str = "qpoases") -> QPSolution:
    """Solve a bounded QP with a CasADi conic solver and verify the KKT conditions.

    Raises:
        InputError: unknown solver name.
        SolverError: the solver failed or its answer does not meet the KKT tolerance.
    """
    import casadi as ca

    if solver not in SOLVERS:
        raise InputError(f"unknown QP solver {solver!r}; choose one of {sorted(SOLVERS)}")
    options, tolerance = SOLVERS[solver]
    h, g, lo, hi = _scaled(problem)
    p = len(g)
    rows, cols = np.nonzero(h)
    conic = _conic(solver, p, None if solver == "qpoases" else (tuple(rows.tolist()), tuple(cols.tolist())))
    with captured_fds(1, 2) as printed:
        result = conic(h=ca.DM(h), g=ca.DM(g), lbx=ca.DM(lo), ubx=ca.DM(hi))
    stats = conic.stats()
    y = np.asarray(result["x"]).ravel()
    status = str(stats.get("return_status", stats.get("success")))
    y_clip = np.clip(y, lo, hi)
    violation = float(np.max(np.abs(y - y_clip))) if p else 0.0
    # multipliers of first-order solvers carry their own error: recompute them from the
    # clipped point, where each bound's sign condition must hold
    grad = h @ y_clip + g
    near = 1e-9 * np.maximum(1.0, np.abs(y_clip))
    at_hi = np.isfinite(hi) & (y_clip >= hi - near) & (grad <= 0)
    at_lo = np.isfinite(lo) & (y_clip <= lo + near) & (grad >= 0)
    lam_fit = np.where(at_hi | at_lo, -grad, 0.0)
    kkt = float(np.max(np.abs(grad + lam_fit)) / max(1.0, float(np.max(np.abs(g))))) if p else 0.0
    if not stats.get("success", False) and kkt > tolerance:
        raise SolverError(f"QP solver {solver} failed ({status}); try another --solver or check the bounds "
                          f"({'; '.join(printed[-1:])})")
    if kkt > tolerance or violation > 1e-6:
        raise SolverError(
            f"QP solver {solver} returned an unverified solution (KKT residual {kkt:.2e} > {tolerance:.0e} or bound "
            f"violation {violation:.2e}); try --solver qpoases"
        )
    big = np.abs(y_clip) > UNBOUNDED_FACTOR
    if np.any(big):
        i = int(np.argmax(np.abs(y_clip)))
        raise SolverError(
            f"QP solver {solver} ({status}) returned parameter {i} at {y_clip[i] * problem.scale[i]:.3g}, "
            f"{abs(y_clip[i]):.1e} x its scale: the problem is unbounded in that direction; add a prior "
            "(--prior auto), bounds (--bounds) or data that excite it"
        )
    x = y_clip * problem.scale
    success = bool(stats.get("success", False))
    warning = None if success else (f"qp-status: solver {solver} reported {status!r}; its answer passes the KKT "
                                    f"check (residual {kkt:.1e})")
    return QPSolution(x, lam_fit / problem.scale, solver, status, kkt, violation, problem.objective(x), success,
                      warning)


def solve_verified(problem: QPProblem, solver: str = "qpoases") -> QPSolution:
    """:func:`solve_qp`, and when the solver does not report success, a second solver too.

    The lower objective of the verified answers wins and carries a named warning
    (``qp-status: ...``) saying what the first solver reported.

    Raises:
        SolverError: neither solver returned a verified answer.
    """
    errors = []
    try:
        first = solve_qp(problem, solver)
        if first.success:
            return first
    except SolverError as exc:
        first = None
        errors.append(str(exc))
    other = "daqp" if solver != "daqp" else "qpoases"
    try:
        second = solve_qp(problem, other)
    except SolverError as exc:
        second = None
        errors.append(str(exc))
    candidates = [c for c in (first, second) if c is not None]
    if not candidates:
        raise SolverError("; ".join(errors))
    best = min(candidates, key=lambda c: c.objective)
    said = first.status if first is not None else errors[0]
    note = (f"qp-status: solver {solver} did not succeed ({said}); kept the verified answer of {best.solver} "
            f"(objective {best.objective:.6g}, KKT residual {best.kkt_residual:.1e})")
    return replace(best, warning=note)


def _spd_solve(h: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(k,) the solution of h x = b for a symmetric positive definite (k, k) h, in numpy.

    The Cholesky factorisation tests definiteness (numpy raises LinAlgError otherwise, as scipy's
    cho_factor did); the solve is LAPACK's gesv, backward stable on a definite h (numpy has no
    triangular solve, and scipy.linalg's import costs the fit's process 0.15-0.3 s).

    Raises:
        numpy.linalg.LinAlgError: h is not positive definite.
    """
    np.linalg.cholesky(h)
    return np.linalg.solve(h, b)


def _box_active_set(h: np.ndarray, g: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                    max_iter: int) -> np.ndarray | None:
    """Minimise ½yᵀhy + gᵀy over lo ≤ y ≤ hi by a primal active set (h positive definite), or None.

    From the unconstrained minimiser clipped to the box (the bounds it violates fixed): solve
    for the free variables with the others at their bounds (one Cholesky); step toward that point until a bound blocks (fix it) or reach it;
    there, release the fixed variable whose multiplier has the wrong sign, or stop: every
    KKT condition holds. None when h is not positive definite on the free set or the
    iterations run out (the caller solves the QP instead).
    """
    p = len(g)
    try:  # start from the unconstrained minimiser clipped, its violated bounds taken as active
        target = _spd_solve(h, -g)
    except np.linalg.LinAlgError:
        target = np.zeros(p)
    fixed = (target <= lo) | (target >= hi)
    y = np.clip(target, lo, hi)
    for _ in range(max_iter):
        free = ~fixed
        if np.any(free):
            rhs = -(g[free] + h[np.ix_(free, fixed)] @ y[fixed])
            try:
                target = _spd_solve(h[np.ix_(free, free)], rhs)
            except np.linalg.LinAlgError:
                return None
            step = target - y[free]
            lo_f, hi_f, y_f = lo[free], hi[free], y[free]
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio = np.where(step < 0, (lo_f - y_f) / step, np.where(step > 0, (hi_f - y_f) / step, np.inf))
            alpha = float(np.min(ratio, initial=np.inf))
            if alpha < 1.0:
                k = int(np.argmin(ratio))
                y[free] = y_f + alpha * step
                index = np.flatnonzero(free)[k]
                y[index] = lo[index] if step[k] < 0 else hi[index]
                fixed[index] = True
                continue
            y[free] = target
        grad = h @ y + g
        wrong = np.where(fixed & (y <= lo), -grad, 0.0) + np.where(fixed & (y >= hi), grad, 0.0)
        worst = int(np.argmax(wrong)) if p else 0
        if not p or wrong[worst] <= 1e-12 * max(1.0, float(np.max(np.abs(g)))):
            return y
        fixed[worst] = False
    return None


def _kkt_at(h: np.ndarray, g: np.ndarray, lo: np.ndarray, hi: np.ndarray, guess: np.ndarray) -> np.ndarray | None:
    """The minimiser of ``½yᵀhy + gᵀy`` over the box if ``guess`` is its active set, else None.

    ``guess`` (k,) is -1 for a variable at its lower bound, +1 at its upper, 0 free (e.g. the
    previous prior weight's answer). The free variables are solved for with the others at their
    bounds; the point is returned only where it is feasible and every multiplier has the right
    sign, with :func:`_box_active_set`'s own tolerance: the same KKT point that routine stops at.
    """
    at_lo, at_hi = guess < 0, guess > 0
    fixed = at_lo | at_hi
    y = np.where(at_lo, lo, np.where(at_hi, hi, 0.0))
    if not np.all(np.isfinite(y)):
        return None
    free = ~fixed
    if np.any(free):
        try:  # definite on the free set, as the active set requires (else the QP solver decides)
            y[free] = _spd_solve(h[np.ix_(free, free)], -(g[free] + h[np.ix_(free, fixed)] @ y[fixed]))
        except np.linalg.LinAlgError:
            return None
        if np.any(y[free] < lo[free]) or np.any(y[free] > hi[free]):
            return None
    grad = h @ y + g
    tol = 1e-12 * max(1.0, float(np.max(np.abs(g), initial=0.0)))
    if np.any(grad[at_lo] < -tol) or np.any(grad[at_hi] > tol):
        return None
    return y


def box_minimiser(h: np.ndarray, g: np.ndarray, lo: np.ndarray, hi: np.ndarray, max_iter: int,
                  guesses: tuple[np.ndarray | None, ...] = ()) -> np.ndarray | None:
    """The minimiser of ``½yᵀhy + gᵀy`` over ``lo ≤ y ≤ hi`` (h (k, k) positive definite), or None.

    Each of ``guesses`` (k,), an active set (-1 lower, +1 upper, 0 free) of a neighbouring
    problem, is tried in turn (:func:`_kkt_at`: accepted only where every KKT condition holds);
    else the primal active set (:func:`_box_active_set`). None: h not definite on a free set,
    or the iterations ran out.
    """
    tried: list[bytes] = []
    for guess in guesses:
        if guess is None or guess.tobytes() in tried:
            continue
        tried.append(guess.tobytes())
        y = _kkt_at(h, g, lo, hi, guess)
        if y is not None:
            return y
    return _box_active_set(h, g, lo, hi, max_iter)


def active_bounds(problem: QPProblem, x: np.ndarray) -> np.ndarray:
    """(p,) int8: -1 where x (p,) sits on its lower bound, +1 on its upper, 0 inside; the
    ``guess`` of a next :func:`solve_inside_bounds` on a neighbouring problem."""
    tol = 1e-12 * np.maximum(1.0, np.abs(x))
    return np.where(x <= problem.lower + tol, -1, np.where(x >= problem.upper - tol, 1, 0)).astype(np.int8)


def _reduced_active_set(h: np.ndarray, g: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                        max_iter: int, guess: np.ndarray | None = None) -> np.ndarray | None:
    """:func:`_box_active_set` with the unbounded variables eliminated first, or None.

    A fit's box usually bounds a few variables only (friction and armature >= 0: 14 of 84 for a
    7-joint arm). The others are solved for in closed form, ``y_u = -H_uu⁻¹(H_ub y_b + g_u)``,
    and the active set runs on the Schur complement of the bounded ones: one Cholesky of H_uu
    instead of one per active-set step on the whole matrix. Same minimiser (the problem is
    strictly convex), to rounding.
    """
    bounded = np.isfinite(lo) | np.isfinite(hi)
    if bounded.all() or not bounded.any():
        return box_minimiser(h, g, lo, hi, max_iter, (guess,))
    u, b = np.flatnonzero(~bounded), np.flatnonzero(bounded)
    try:
        chol = np.linalg.cholesky(h[np.ix_(u, u)])
    except np.linalg.LinAlgError:
        return None
    h_ub = h[np.ix_(u, b)]
    sol = np.linalg.solve(chol.T, np.linalg.solve(chol, np.column_stack([h_ub, g[u]])))
    k, m = sol[:, :-1], sol[:, -1]
    h_red = h[np.ix_(b, b)] - h_ub.T @ k
    h_red, g_red = 0.5 * (h_red + h_red.T), g[b] - h_ub.T @ m
    y_b = box_minimiser(h_red, g_red, lo[b], hi[b], max_iter, (guess[b] if guess is not None else None,))
    if y_b is None:
        return None
    y = np.empty_like(g)
    y[b] = y_b
    y[u] = -(m + k @ y_b)
    return y


def solve_inside_bounds(problem: QPProblem, solver: str = "qpoases", guess: np.ndarray | None = None) -> np.ndarray:
    """(p,) the QP's minimiser by a small dense active set (:func:`_box_active_set`), else the QP solver.

    The active set ends where the KKT conditions hold, so its answer is the bounded minimiser
    the QP solver finds (to rounding: a test compares them), in a few Cholesky solves of at
    most p × p instead of a conic solver's set-up and iterations. For the many small QPs of
    cross-validation, whose answers are scored, not reported; when H is not positive definite
    or the iterations run out, :func:`solve_verified` solves it. ``guess`` (p,), an active set
    from :func:`active_bounds` of a neighbouring problem, is tried first (checked by KKT).
    """
    h, g, lo, hi = _scaled(problem)
    y = _reduced_active_set(h, g, lo, hi, max_iter=4 * len(g) + 10, guess=guess)
    if y is None or not np.all(np.isfinite(y)) or np.max(np.abs(y), initial=0.0) > UNBOUNDED_FACTOR:
        return solve_verified(problem, solver).x
    return y * problem.scale


def solve_bvls(problem: QPProblem) -> np.ndarray:
    """The same problem with scipy's bounded-variable least squares (a reference, for tests and bench).

    ``½ xᵀHx + gᵀx = ½ ‖Lᵀx + L⁻¹g‖² + const`` with ``H = L Lᵀ``; needs H positive definite.
    """
    import scipy.linalg
    import scipy.optimize

    h, g, lo, hi = _scaled(problem)
    chol = scipy.linalg.cholesky(h, lower=True)
    rhs = -scipy.linalg.solve_triangular(chol, g, lower=True)
    res = scipy.optimize.lsq_linear(chol.T, rhs, bounds=(lo, hi), method="bvls", tol=1e-14, max_iter=10000)
    return np.clip(res.x, lo, hi) * problem.scale
