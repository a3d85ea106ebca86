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
           "scaled_arrays", "verified_solution"]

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


def scaled_arrays(problem: QPProblem) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(H, g, lower, upper) in the scaled variables y = x / scale the solvers see."""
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
    h, g, lo, hi = scaled_arrays(problem)
    p = len(g)
    rows, cols = np.nonzero(h)
    conic = _conic(solver, p, None if solver == "qpoases" else (tuple(rows.tolist()), tuple(cols.tolist())))
    with captured_fds(1, 2) as printed:
        result = conic(h=ca.DM(h), g=ca.DM(g), lbx=ca.DM(lo), ubx=ca.DM(hi))
    stats = conic.stats()
    y = np.asarray(result["x"]).ravel()
    status = str(stats.get("return_status", stats.get("success")))
    return verified_solution(problem, y, solver, status, bool(stats.get("success", False)), tolerance,
                             printed[-1:])


def verified_solution(problem: QPProblem, y: np.ndarray, solver: str, status: str, success: bool, tolerance: float,
                      printed: tuple[str, ...] | list[str] = ()) -> QPSolution:
    """A solver's answer y (p,) in scaled variables, checked (KKT residual within ``tolerance``,
    bounds, boundedness) and returned in the caller's units.

    Raises:
        SolverError: the answer fails a check (or the solver failed and its answer is not a KKT point).
    """
    h, g, lo, hi = scaled_arrays(problem)
    p = len(g)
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
    if not success and kkt > tolerance:
        raise SolverError(f"QP solver {solver} failed ({status}); try another --solver or check the bounds "
                          f"({'; '.join(printed)})")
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


def solve_bvls(problem: QPProblem) -> np.ndarray:
    """The same problem with scipy's bounded-variable least squares (a reference, for tests and bench).

    ``½ xᵀHx + gᵀx = ½ ‖Lᵀx + L⁻¹g‖² + const`` with ``H = L Lᵀ``; needs H positive definite.
    """
    import scipy.linalg
    import scipy.optimize

    h, g, lo, hi = scaled_arrays(problem)
    chol = scipy.linalg.cholesky(h, lower=True)
    rhs = -scipy.linalg.solve_triangular(chol, g, lower=True)
    res = scipy.optimize.lsq_linear(chol.T, rhs, bounds=(lo, hi), method="bvls", tol=1e-14, max_iter=10000)
    return np.clip(res.x, lo, hi) * problem.scale
