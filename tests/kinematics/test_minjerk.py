"""Minimum jerk: the report's minjerkstep and the closed-form profile."""

from __future__ import annotations

import numpy as np
import pytest

from sysid.errors import InputError
from sysid.kinematics import MINJERK_PEAK_VELOCITY_FACTOR, minjerk_profile, minjerk_step


def _run_steps(x0: np.ndarray, goal: np.ndarray, tmove: float, dt: float) -> tuple[np.ndarray, ...]:
    x, xd, xdd, left = x0.copy(), np.zeros_like(x0), np.zeros_like(x0), tmove
    xs, vs, acs = [x], [xd], [xdd]
    while left > 0.0:
        x, xd, xdd, left = minjerk_step(x, xd, xdd, goal, left, dt)
        xs.append(x), vs.append(xd), acs.append(xdd)
    return np.array(xs), np.array(vs), np.array(acs)


def test_profile_rests_at_both_ends_and_peaks_at_1_875_d_over_t():
    start, goal, T = np.array([0.1, -0.2, 0.0]), np.array([0.3, 0.1, -0.25]), 1.6
    t = np.linspace(0.0, T, 1601)  # τ = 0.5 is on the grid
    x, v, a = minjerk_profile(start, goal, T, t)
    for k in (0, -1):  # the polynomials vanish exactly at τ = 0 and τ = 1 (rounding only)
        assert np.abs(v[k]).max() < 1e-12 and np.abs(a[k]).max() < 1e-12
    np.testing.assert_allclose(x[0], start, atol=1e-15)
    np.testing.assert_allclose(x[-1], goal, atol=1e-15)
    D = goal - start
    np.testing.assert_allclose(np.abs(v).max(axis=0), MINJERK_PEAK_VELOCITY_FACTOR * np.abs(D) / T, rtol=1e-12)
    np.testing.assert_allclose(v[800], 1.875 * D / T, rtol=1e-12)  # the peak is at t = T/2
    speed = np.linalg.norm(v, axis=1)  # the straight-line speed too: 1.875·|D|/T
    assert speed.max() == pytest.approx(1.875 * np.linalg.norm(D) / T, rel=1e-12)


def test_steps_from_rest_sample_the_closed_form():
    x0, goal, T, dt = np.array([0.05, 0.16, -0.25]), np.array([0.2, 0.1, -0.05]), 2.0, 0.008
    xs, vs, acs = _run_steps(x0, goal, T, dt)
    assert len(xs) == 251  # T/dt steps, then "arrived"
    t = np.arange(len(xs)) * dt
    x_ref, v_ref, a_ref = minjerk_profile(x0, goal, T, t)
    # re-planning from a point of the quintic gives the same quintic: only rounding accumulates
    # over 250 steps (~1e-13 m); 1e-10 is generous
    np.testing.assert_allclose(xs, x_ref, atol=1e-10)
    np.testing.assert_allclose(vs, v_ref, atol=1e-9)
    np.testing.assert_allclose(acs, a_ref, atol=1e-8)
    assert np.abs(vs[0]).max() == 0.0 and np.abs(acs[0]).max() == 0.0  # starts at rest
    np.testing.assert_array_equal(xs[-1], goal)  # ends exactly at the goal, at rest
    assert np.abs(vs[-1]).max() == 0.0 and np.abs(acs[-1]).max() == 0.0
    D = np.linalg.norm(goal - x0)
    assert np.linalg.norm(vs, axis=1).max() == pytest.approx(1.875 * D / T, rel=1e-9)  # t = T/2 is a step


def test_step_returns_the_time_left_and_arrives():
    x, xd, xdd, left = minjerk_step(0.0, 0.0, 0.0, 1.0, 0.5, 0.1)
    assert left == pytest.approx(0.4) and 0.0 < float(x) < 0.1 and float(xd) > 0.0
    x, xd, xdd, left = minjerk_step(0.7, 0.3, -1.0, 1.0, 0.05, 0.1)  # less than one period left
    assert (float(x), float(xd), float(xdd), left) == (1.0, 0.0, 0.0, 0.0)


def test_goal_change_mid_move_keeps_position_and_velocity_continuous():
    dt = 0.008
    x, xd, xdd, left = np.zeros(2), np.zeros(2), np.zeros(2), 1.0
    for _ in range(60):
        x, xd, xdd, left = minjerk_step(x, xd, xdd, np.array([0.2, 0.0]), left, dt)
    x1, xd1, _, _ = minjerk_step(x, xd, xdd, np.array([0.0, 0.2]), left + 0.5, dt)  # new goal, more time
    # one 8 ms step moves the state by about velocity·dt; no jump to the new goal
    assert np.linalg.norm(x1 - x) < 2.0 * np.linalg.norm(xd) * dt + 1e-4
    assert np.linalg.norm(xd1 - xd) < 0.1


def test_bad_inputs():
    with pytest.raises(InputError, match="dt > 0"):
        minjerk_step(0.0, 0.0, 0.0, 1.0, 1.0, 0.0)
    with pytest.raises(InputError, match="one shape"):
        minjerk_step(np.zeros(3), np.zeros(2), 0.0, np.ones(3), 1.0, 0.01)
    with pytest.raises(InputError, match="duration T > 0"):
        minjerk_profile(0.0, 1.0, 0.0, np.zeros(3))
