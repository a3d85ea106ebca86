"""The numpy box active set (sysid.estimation.box_qp) against qpOASES through CasADi."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sysid.estimation.box_qp import ACTIVE_SET, TOLERANCE, active_bounds, solve, solve_active_set, solve_inside_bounds
from sysid.estimation.qp import QPProblem, solve_verified


def _random_problem(seed: int, p: int, bounded: float) -> QPProblem:
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(2 * p + 3, p))
    h = a.T @ a + 1e-6 * np.eye(p)
    g = -h @ rng.normal(size=p) * 2.0
    lower = np.where(rng.random(p) < bounded, rng.normal(size=p) * 0.5, -np.inf)
    upper = np.where(rng.random(p) < bounded / 2, np.where(np.isfinite(lower), lower, 0.0) + rng.random(p), np.inf)
    return QPProblem(h, g, lower, upper, np.exp(rng.normal(size=p)))


@settings(max_examples=30, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**16), p=st.integers(1, 40), bounded=st.floats(0.0, 1.0))
def test_active_set_finds_the_qp_solvers_minimiser(seed, p, bounded):
    """The cross-validation fast path (solve_inside_bounds) against qpOASES on random convex QPs
    with lower, upper and two-sided bounds, many of them active."""

    problem = _random_problem(seed, p, bounded)
    lower, upper = problem.lower, problem.upper
    rng = np.random.default_rng(seed + 1)
    fast, reference = solve_inside_bounds(problem), solve_verified(problem).x
    # Feasible: the solve runs in scaled coordinates y = x / scale, so a bound is met to the
    # rounding of (bound / scale) · scale, 1 ulp-level: 1e-14 relative.
    slack = 1e-14 * np.maximum(1.0, np.abs(fast))
    assert np.all(fast >= lower - slack) and np.all(fast <= upper + slack)
    # Both are the unique minimiser of a strictly convex QP: equal up to the conditioning of h
    # (qpOASES stops at its own 1e-10-level KKT tolerance), and never a worse objective.
    assert problem.objective(fast) <= problem.objective(reference) + 1e-9 * max(1.0, abs(problem.objective(reference)))
    np.testing.assert_allclose(fast, reference, rtol=1e-6, atol=1e-6 * max(1.0, float(np.max(np.abs(reference)))))
    # a guessed active set (cross-validation passes the previous prior weight's) is only a
    # shortcut: the right one, a wrong one and none give the same minimiser, to the rounding of
    # two different sequences of solves on h (1e-9 relative: h's condition is up to ~1e6 here)
    scale_x = max(1.0, float(np.max(np.abs(fast))))
    right = solve_inside_bounds(problem, guess=active_bounds(problem, fast))
    wrong = solve_inside_bounds(problem, guess=rng.integers(-1, 2, p).astype(np.int8))
    np.testing.assert_allclose(right, fast, rtol=1e-9, atol=1e-9 * scale_x)
    np.testing.assert_allclose(wrong, fast, rtol=1e-9, atol=1e-9 * scale_x)


def test_a_right_guess_skips_the_active_set_iterations(monkeypatch):
    """With the right active set guessed, the answer comes from one KKT check, no iteration."""
    import sysid.estimation.box_qp as qp_module

    rng = np.random.default_rng(3)
    p = 12
    a = rng.normal(size=(30, p))
    h = a.T @ a + 1e-6 * np.eye(p)
    problem = QPProblem(h, -h @ rng.normal(size=p) * 2.0, np.where(np.arange(p) < 6, 0.0, -np.inf),
                        np.full(p, np.inf), np.ones(p))
    x = qp_module.solve_inside_bounds(problem)
    guess = qp_module.active_bounds(problem, x)
    assert np.any(guess != 0)  # some bounds are active: the test exercises the shortcut
    monkeypatch.setattr(qp_module, "_box_active_set", lambda *a, **k: pytest.fail("iterated despite a right guess"))
    np.testing.assert_allclose(qp_module.solve_inside_bounds(problem, guess=guess), x, rtol=1e-10, atol=1e-10)


def test_active_set_hands_a_singular_problem_to_the_qp_solver(monkeypatch):
    import sysid.estimation.box_qp as qp_module

    calls = []
    real = qp_module.solve_verified
    monkeypatch.setattr(qp_module, "solve_verified", lambda problem, solver="qpoases": calls.append(solver) or real(problem, solver))
    h = np.diag([1.0, 0.0])
    problem = QPProblem(h, np.array([1.0, 0.0]), np.array([0.0, -1.0]), np.array([1.0, 1.0]), np.ones(2))
    x = qp_module.solve_inside_bounds(problem)
    assert calls == ["qpoases"] and x[0] == pytest.approx(0.0, abs=1e-9)


def test_active_set_hands_a_singular_free_block_to_the_qp_solver(monkeypatch):
    """The unbounded variables are eliminated first (one Cholesky of their block): a block that
    is not positive definite goes to the QP solver, as a singular whole problem does."""
    import sysid.estimation.box_qp as qp_module

    calls = []
    real = qp_module.solve_verified
    monkeypatch.setattr(qp_module, "solve_verified", lambda problem, solver="qpoases": calls.append(solver) or real(problem, solver))
    h = np.diag([0.0, 1.0])
    problem = QPProblem(h, np.array([0.0, 1.0]), np.array([-np.inf, 0.0]), np.array([np.inf, np.inf]), np.ones(2))
    x = qp_module.solve_inside_bounds(problem)
    assert calls == ["qpoases"] and x[1] == pytest.approx(0.0, abs=1e-9)


@settings(max_examples=30, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**16), p=st.integers(1, 40), bounded=st.floats(0.0, 1.0))
def test_the_reported_active_set_answer_is_qpoases_verified_answer(seed, p, bounded):
    """The fit's default solver: the same minimiser as qpOASES (to its tolerance), a KKT residual
    within qpOASES's own, never a worse objective, and named in the solution."""
    problem = _random_problem(seed, p, bounded)
    ours, reference = solve_active_set(problem), solve_verified(problem, "qpoases")
    assert ours.solver == ACTIVE_SET and ours.success and ours.warning is None
    assert ours.kkt_residual <= TOLERANCE and ours.bound_violation == 0.0
    assert ours.objective <= reference.objective + 1e-9 * max(1.0, abs(reference.objective))
    np.testing.assert_allclose(ours.x, reference.x, rtol=1e-6, atol=1e-6 * max(1.0, float(np.max(np.abs(reference.x)))))
    # the multipliers: zero off the active bounds, the gradient's sign on them
    lam, on = ours.lam, active_bounds(problem, ours.x)
    assert np.all(lam[on == 0] == 0.0) and np.all(lam[on < 0] <= 0.0) and np.all(lam[on > 0] >= 0.0)


def test_a_problem_the_active_set_cannot_decide_goes_to_qpoases_and_says_so():
    h = np.diag([1.0, 0.0])  # singular: the free block of the second variable is not definite
    problem = QPProblem(h, np.array([1.0, 0.0]), np.array([0.0, -1.0]), np.array([1.0, 1.0]), np.ones(2))
    sol = solve(problem)
    assert sol.solver == "qpoases" and sol.x[0] == pytest.approx(0.0, abs=1e-9)
    assert solve(problem, "daqp").solver == "daqp"  # a named conic solver is used as asked


def test_a_default_fit_names_the_active_set_and_loads_no_casadi(tmp_path):
    """params.json says which solver answered; the process never imports CasADi (its import is
    a twentieth of a short fit's process) unless a fallback needs it."""
    import subprocess
    import sys

    from sysid.dataset import write_dataset
    from sysid.model import load_robot
    from sysid.regressor import Regressor

    from tests.helpers import synthetic_dataset

    robot = load_robot("ever6")
    path = tmp_path / "log.mcap"
    write_dataset(synthetic_dataset(robot, Regressor(robot).nominal(), seconds=8.0, seed=2), path)
    out = tmp_path / "params.json"
    code = ("import sys\nfrom sysid_cli.app import main\n"
            "code = main(['fit', 'ever6', %r, '--cutoff', '20', '--prior', '0.001', '-o', %r, '--json'])\n"
            "assert code == 0, code\nprint('casadi' in sys.modules, file=sys.stderr)") % (str(path), str(out))
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr[-2000:]
    assert run.stderr.strip().splitlines()[-1] == "False"
    assert json.loads(out.read_text())["fit"]["solver"]["name"] == ACTIVE_SET
