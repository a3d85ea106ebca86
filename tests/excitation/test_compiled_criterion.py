"""The compiled criterion and torque kernels (sysid.excitation.compiled_criterion): exact values and gradients."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sysid.excitation import Timing, paper_series
from sysid.excitation.compiled_criterion import compiled_criterion, objective_and_gradient
from sysid.excitation.criteria import spectrum_criteria
from sysid.excitation.limits import nominal_torque_partials
from sysid.excitation.optimize import optimization_grid
from sysid.excitation.window import trajectory_basis
from sysid.model import load_robot
from sysid.regressor import Regressor, base_parameters

JOINTS = ["r_joint1", "r_joint4"]  # the robot of tests/excitation/test_nlp.py: one kernel compile


@pytest.fixture(scope="module")
def setup():
    robot = load_robot("ever6", joints=JOINTS)
    regressor = Regressor(robot)
    base = base_parameters(regressor)
    timing = Timing(1.57, 2, None, 50.0)
    t, weight = optimization_grid(timing, 5, 8)
    bases = trajectory_basis(timing, 5, t)
    return robot, regressor, base, compiled_criterion(regressor, base), bases, weight


def _states(bases, x, n):
    c = np.asarray(x).reshape(n, -1).T
    return tuple(b @ c for b in bases)


def test_kernels_match_pinocchio(setup):
    robot, regressor, base, kernels, bases, _ = setup
    x = paper_series(robot).vector().reshape(-1)
    q, dq, ddq = _states(bases, x, robot.dof)
    want = base.reduce(regressor.matrix(q, dq, ddq))
    # same Newton-Euler algebra, other operation order: round-off only (max |Y| ~ 10)
    assert np.max(np.abs(kernels.base_regressor(q, dq, ddq) - want)) < 1e-11 * max(1.0, np.max(np.abs(want)))
    tau, jac = kernels.torque(q, dq, ddq)
    tau_p, jq, jv, ja = nominal_torque_partials(regressor, q, dq, ddq)
    n = robot.dof
    np.testing.assert_allclose(tau, tau_p, rtol=0, atol=1e-10)  # round-off of N·m-sized torques
    for got, ref in ((jac[:, :, :n], jq), (jac[:, :, n:2 * n], jv), (jac[:, :, 2 * n:], ja)):
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-10)  # against pinocchio's analytic derivatives


def test_exact_value_is_the_condition_number(setup):
    robot, _, _, kernels, bases, weight = setup
    x = paper_series(robot).vector().reshape(-1)
    value, _ = objective_and_gradient(kernels, bases, weight, x, math.inf)
    y = kernels.base_regressor(*_states(bases, x, robot.dof))
    kappa, _ = spectrum_criteria((np.sqrt(weight)[:, None, None] * y).reshape(-1, y.shape[2]))
    assert value == pytest.approx(math.log(kappa), rel=1e-9)  # eigenvalues vs singular values: round-off


@settings(max_examples=12, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10_000), sharpness=st.sampled_from([4.0, 12.0, 48.0]))
def test_gradient_matches_finite_differences(setup, seed, sharpness):
    robot, _, _, kernels, bases, weight = setup
    rng = np.random.default_rng(seed)
    x = paper_series(robot).vector().reshape(-1) + 0.05 * rng.standard_normal(robot.dof * 11)
    direction = rng.standard_normal(x.size)
    direction /= np.linalg.norm(direction)
    value, grad = objective_and_gradient(kernels, bases, weight, x, sharpness)
    h = 1e-6
    fd = (objective_and_gradient(kernels, bases, weight, x + h * direction, sharpness)[0]
          - objective_and_gradient(kernels, bases, weight, x - h * direction, sharpness)[0]) / (2 * h)
    # central difference of a smooth function: truncation ~h²·F''' ~1e-11, round-off ~1e-16·|F|/h ~1e-9;
    # the directional derivative is of order 1-10 here
    assert grad @ direction == pytest.approx(fd, rel=1e-5, abs=1e-6)


def test_casadi_fallback_gives_the_same_numbers(setup, monkeypatch):
    robot, regressor, base, kernels, bases, weight = setup
    monkeypatch.setenv("SYSID_REGRESSOR_KERNEL", "pinocchio")  # no compiled code: CasADi's virtual machine
    fallback = compiled_criterion(regressor, base)
    assert fallback.library is None
    x = paper_series(robot).vector().reshape(-1)
    v1, g1 = objective_and_gradient(kernels, bases, weight, x, 12.0)
    v2, g2 = objective_and_gradient(fallback, bases, weight, x, 12.0)
    assert v1 == pytest.approx(v2, rel=1e-12)  # the same expressions evaluated twice: round-off
    np.testing.assert_allclose(g1, g2, rtol=1e-9, atol=1e-12)
