"""Box-constrained QPs by a small dense primal active set, in numpy.

A fit's QP (:mod:`sysid.estimation.qp`) bounds a few variables only, and its Hessian is definite
wherever the data or the prior see every direction. There the primal active set
(:func:`box_minimiser`: a Cholesky solve per change of the active set) ends exactly where every
KKT condition holds, the minimiser a conic solver converges to, in a few solves of at most
p × p and without loading CasADi (0.04-0.06 s of a short fit's process). It serves:

* the many small QPs of cross-validation (:func:`solve_inside_bounds`), scored, not reported;
* the reported fit with ``--solver active-set``, the default (:func:`solve_active_set`): its
  answer passes the same KKT check as a conic solver's (:func:`sysid.estimation.qp.verified_solution`,
  residual at most :data:`TOLERANCE`); where the active set cannot decide (a Hessian not
  definite on a free set, the iterations run out) qpOASES solves the problem through CasADi
  (:func:`sysid.estimation.qp.solve_verified`) and params.json names it.
"""

from __future__ import annotations

import numpy as np

from sysid.errors import SolverError
from sysid.estimation.qp import UNBOUNDED_FACTOR, QPProblem, QPSolution, scaled_arrays, solve_verified, verified_solution

__all__ = ["ACTIVE_SET", "TOLERANCE", "active_bounds", "box_minimiser", "solve", "solve_active_set",
           "solve_inside_bounds"]

#: The name of the active-set solver (``--solver active-set``).
ACTIVE_SET = "active-set"
#: Relative KKT residual its answers must meet: qpOASES's (an exact active set stops at 1e-12).
TOLERANCE = 1e-7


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
    Index arrays, not masks: cross-validation calls it for every fold and weight (28 times a cut-off).
    """
    at_lo, at_hi = np.flatnonzero(guess < 0), np.flatnonzero(guess > 0)
    free = np.flatnonzero(guess == 0)
    y = np.zeros(len(g))
    y[at_lo], y[at_hi] = lo[at_lo], hi[at_hi]
    if not np.isfinite(y).all():
        return None
    if len(free):
        fixed = np.flatnonzero(guess != 0)
        try:  # definite on the free set, as the active set requires (else the QP solver decides)
            y_f = _spd_solve(h[free[:, None], free], -(g[free] + h[free[:, None], fixed] @ y[fixed]))
        except np.linalg.LinAlgError:
            return None
        if (y_f < lo[free]).any() or (y_f > hi[free]).any():
            return None
        y[free] = y_f
    grad = h @ y + g
    tol = 1e-12 * max(1.0, float(np.abs(g).max(initial=0.0)))
    if (grad[at_lo] < -tol).any() or (grad[at_hi] > tol).any():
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


def solve_inside_bounds(problem: QPProblem, solver: str = ACTIVE_SET, guess: np.ndarray | None = None) -> np.ndarray:
    """(p,) the QP's minimiser by a small dense active set (:func:`_box_active_set`), else the QP solver.

    The active set ends where the KKT conditions hold, so its answer is the bounded minimiser
    the QP solver finds (to rounding: a test compares them), in a few Cholesky solves of at
    most p × p instead of a conic solver's set-up and iterations. For the many small QPs of
    cross-validation, whose answers are scored, not reported; when H is not positive definite
    or the iterations run out, ``solver`` solves it (qpOASES for the active set's own name). ``guess`` (p,), an active set
    from :func:`active_bounds` of a neighbouring problem, is tried first (checked by KKT).
    """
    h, g, lo, hi = scaled_arrays(problem)
    y = _reduced_active_set(h, g, lo, hi, max_iter=4 * len(g) + 10, guess=guess)
    if y is None or not np.all(np.isfinite(y)) or np.max(np.abs(y), initial=0.0) > UNBOUNDED_FACTOR:
        # the active set has just failed on this very problem: straight to a conic solver
        return solve_verified(problem, "qpoases" if solver == ACTIVE_SET else solver).x
    return y * problem.scale


def solve_active_set(problem: QPProblem, fallback: str = "qpoases") -> QPSolution:
    """The verified minimiser by the active set, else by ``fallback`` through CasADi (see the module).

    Raises:
        SolverError: neither gives a verified answer.
    """
    h, g, lo, hi = scaled_arrays(problem)
    y = _reduced_active_set(h, g, lo, hi, max_iter=4 * len(g) + 10)
    if y is not None and np.all(np.isfinite(y)) and np.max(np.abs(y), initial=0.0) <= UNBOUNDED_FACTOR:
        try:
            return verified_solution(problem, y, ACTIVE_SET, "KKT point", True, TOLERANCE)
        except SolverError:
            pass  # rounding on an ill-conditioned free set: the conic solver decides
    return solve_verified(problem, fallback)


def solve(problem: QPProblem, solver: str = ACTIVE_SET) -> QPSolution:
    """The verified minimiser by ``solver``: :data:`ACTIVE_SET` (:func:`solve_active_set`) or a
    CasADi conic solver (:func:`sysid.estimation.qp.solve_verified`).

    Raises:
        InputError: unknown solver. SolverError: no verified answer.
    """
    return solve_active_set(problem) if solver == ACTIVE_SET else solve_verified(problem, solver)
