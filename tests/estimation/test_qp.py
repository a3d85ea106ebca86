"""The bounded QP with CasADi equals scipy's bounded least squares (sysid.estimation.qp)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sysid.errors import InputError, SolverError
from sysid.estimation import SOLVERS, QPProblem, default_bounds, solve_bvls, solve_qp
from sysid.estimation.bounds import Bounds
from sysid.regressor import Regressor

from tests.helpers import synthetic_dataset


def _problem(seed: int, p: int = 25) -> QPProblem:
    rng = np.random.default_rng(seed)
    m = rng.standard_normal((4 * p, p)) * rng.uniform(0.1, 10, p)
    h = m.T @ m
    x_free = rng.standard_normal(p) * 2
    g = -h @ x_free  # unconstrained optimum at x_free, many bounds active at ±1
    return QPProblem(h, g, -np.ones(p), np.ones(p), scale=rng.uniform(0.5, 2, p))


@pytest.mark.parametrize("solver", sorted(SOLVERS))
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_casadi_solvers_equal_bvls(solver, seed):
    problem = _problem(seed)
    ref = solve_bvls(problem)
    sol = solve_qp(problem, solver)
    # tolerance per solver: active-set solvers are exact to round-off; first-order ones (osqp)
    # and interior point (highs) to their own KKT tolerance, scaled by the problem's conditioning
    tol = {"qpoases": 1e-9, "daqp": 1e-9, "proxqp": 1e-7, "highs": 1e-5, "osqp": 1e-4}[solver]
    np.testing.assert_allclose(sol.x, ref, atol=tol)
    assert sol.kkt_residual <= SOLVERS[solver][1]
    assert np.any(sol.lam != 0)  # bounds are active and their multipliers reported


def test_regression_problem_matches_bvls(ever6):
    """On a real regression (ever6, synthetic data), the QP of eq. 7 equals BVLS on the same problem."""
    from sysid.estimation import FitOptions, dataset_normal_equations, fit_normal_equations
    from sysid.signals import Preprocessing

    reg = Regressor(ever6)
    ds = synthetic_dataset(ever6, reg.nominal() * 1.05, seconds=30.0, seed=4)
    ne = dataset_normal_equations(reg, ds, Preprocessing.default_for(0.01), 0.01)
    bounds = default_bounds(reg.names, reg.nominal(), 0.03)  # tight: the 5 % truth sits outside, bounds bind
    result = fit_normal_equations(reg, ne, bounds, FitOptions())
    lam = result.regularization["weight"]
    assert lam > 0 and result.regularization["directions"] == reg.n_params - result.base.rank
    ref = solve_bvls(result.problem)
    # same problem, two algorithms (active set in qpOASES, BVLS in scipy): they agree to
    # round-off amplified by the scaled problem's conditioning (~1e4 here)
    scale = np.maximum(np.abs(ref), result.problem.scale)
    assert np.max(np.abs(result.qp.x - ref) / scale) < 1e-7
    # the regularisation acts only on directions the data cannot see: it annihilates the
    # identifiable ones (rows of E, in scaled coordinates)
    a, _, _ = ne.weighted()
    reg_matrix = result.problem.H - a
    s = result.problem.scale
    identifiable = s[:, None] * (result.base.E * s).T  # φ-space images of the identifiable directions
    assert np.max(np.abs(reg_matrix @ identifiable)) < 1e-9 * lam * np.max(np.abs(identifiable))
    assert len(bounds.at_bounds(result.phi)) > 0


def test_infeasible_and_contradictory_bounds():
    with pytest.raises(InputError, match="contradictory bounds for a.m"):
        Bounds(("a.m",), np.array([2.0]), np.array([1.0]))
    with pytest.raises(SolverError, match="infeasible bounds"):
        QPProblem(np.eye(1), np.zeros(1), np.array([1.0]), np.array([0.0]))
    with pytest.raises(InputError, match="unknown QP solver"):
        solve_qp(_problem(0), "gurobi")


def test_unbounded_qp_is_an_error_not_a_result():
    """A direction with no curvature and a slope (the QP of a parameter nothing excites, with
    round-off in g) is unbounded: every solver path ends in SolverError, never |x| ~ 1e15."""
    from sysid.errors import SolverError
    from sysid.estimation.qp import solve_verified

    h = np.diag([1.0, 0.0])
    problem = QPProblem(h, np.array([1.0, -1e-3]), np.full(2, -np.inf), np.full(2, np.inf), np.ones(2))
    with pytest.raises(SolverError):
        solve_verified(problem)


def test_solver_that_does_not_succeed_is_named_or_refused(monkeypatch):
    """A solver status other than success is re-solved by a second solver and kept only with a
    named warning; when the second fails too, the fit fails (no silent acceptance)."""
    import sysid.estimation.qp as qp_module
    from sysid.errors import SolverError

    problem = _problem(0)
    real = qp_module.solve_qp

    def flaky(problem, solver="qpoases"):
        sol = real(problem, solver)
        if solver == "qpoases":
            from dataclasses import replace

            return replace(sol, success=False, status="Maximum number of working set recalculations performed.")
        return sol

    monkeypatch.setattr(qp_module, "solve_qp", flaky)
    sol = qp_module.solve_verified(problem, "qpoases")
    assert sol.warning and sol.warning.startswith("qp-status:") and "working set" in sol.warning

    def broken(problem, solver="qpoases"):
        raise SolverError(f"{solver} failed")

    monkeypatch.setattr(qp_module, "solve_qp", broken)
    with pytest.raises(SolverError):
        qp_module.solve_verified(problem, "qpoases")


def test_a_reused_conic_solver_returns_the_same_bits_as_a_new_one():
    import sysid.estimation.qp as qp_module

    for solver in ("qpoases", "daqp"):
        problem = _problem(3)
        qp_module._conic.cache_clear()
        fresh = solve_qp(problem, solver)
        reused = solve_qp(_problem(3), solver)
        assert qp_module._conic.cache_info().hits >= 1
        assert np.array_equal(fresh.x, reused.x) and fresh.status == reused.status


