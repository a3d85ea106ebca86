"""Rest windows: quintic blends, C2 joins, whole periods, the time grid (sysid.excitation.window)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sysid.errors import InputError
from sysid.excitation import FourierSeries, Timing, build_trajectory, quintic_from_rest, trajectory_basis


def _series(seed: int, n: int = 3, n_h: int = 4, omega_f: float = 1.3) -> FourierSeries:
    rng = np.random.default_rng(seed)
    return FourierSeries(omega_f, rng.normal(size=(n, n_h)), rng.normal(size=(n, n_h)), rng.normal(size=n))


def _state(series: FourierSeries, timing: Timing, t: np.ndarray) -> np.ndarray:
    c = series.vector().T
    return np.stack([b @ c for b in trajectory_basis(timing, series.n_harmonics, t)])  # (3, M, n)


def test_quintic_shape_functions_meet_their_end_conditions():
    h, dh, ddh = quintic_from_rest(np.array([0.0, 1.0]))
    np.testing.assert_allclose(np.vstack([h[0], dh[0], ddh[0]]), 0.0, atol=1e-15)  # exact polynomials
    np.testing.assert_allclose(h[1], [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(dh[1], [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(ddh[1], [0, 0, 1], atol=1e-12)


@pytest.mark.parametrize("seed", range(5))
def test_c2_at_both_joins_and_rest_at_both_ends(seed):
    series = _series(seed)
    timing = Timing(series.omega_f, periods=2, window_s=1.7, rate=50)
    eps = 1e-7
    for join in (timing.series_offset, timing.series_end):
        state = _state(series, timing, np.array([join - eps, join + eps]))
        left, right = state[:, 0], state[:, 1]
        # across a C2 join q, dq, ddq change by at most (next derivative)·2ε; jerk here is < 1e3
        np.testing.assert_allclose(left, right, rtol=0, atol=1e3 * 2 * eps)
    ends = _state(series, timing, np.array([0.0, timing.duration]))
    np.testing.assert_allclose(ends[0], np.vstack([series.q0, series.q0]), rtol=0, atol=1e-12)  # at the offsets
    np.testing.assert_allclose(ends[1:], 0.0, rtol=0, atol=1e-12)  # at rest: dq = ddq = 0 up to round-off


@pytest.mark.parametrize("seed", range(3))
def test_velocity_and_acceleration_are_the_derivatives_of_position(seed):
    series = _series(seed)
    timing = Timing(series.omega_f, periods=1, rate=200)
    rng = np.random.default_rng(seed)
    t = rng.uniform(0.01, timing.duration - 0.01, 200)
    h = 1e-5
    q_m, q_0, q_p = (_state(series, timing, t + d)[0] for d in (-h, 0.0, h))
    dq, ddq = _state(series, timing, t)[1:]
    # central differences: error ~ h²·(third derivative) ~ 1e-8, round-off ~ 1e-16/h² ~ 1e-6 for ddq
    np.testing.assert_allclose((q_p - q_m) / (2 * h), dq, rtol=0, atol=1e-6)
    np.testing.assert_allclose((q_p - 2 * q_0 + q_m) / h**2, ddq, rtol=0, atol=1e-3)


def test_whole_periods_and_the_time_grid():
    timing = Timing(1.57, periods=3, rate=100)
    assert timing.series_offset == pytest.approx(math.pi / 1.57)  # default window: half a period
    assert timing.series_end - timing.series_offset == pytest.approx(3 * 2 * math.pi / 1.57)
    t = timing.times()
    assert t[0] == 0.0 and t[-1] == pytest.approx(timing.duration) and t.size == timing.n_samples
    np.testing.assert_allclose(np.diff(t), 0.01, rtol=0, atol=1e-12)  # uniform grid
    # the end blend is lengthened by less than one sample so that the last sample is the end
    assert timing.series_offset <= timing.end_window_s < timing.series_offset + 0.01 + 1e-12
    assert timing.series_end + timing.end_window_s == pytest.approx(timing.duration, abs=1e-12)


def test_trajectory_is_at_rest_at_first_and_last_sample():
    series = _series(9, n=2)
    timing = Timing(series.omega_f, periods=2, rate=100)
    traj = build_trajectory(series, timing, ("a", "b"))
    for k in (0, -1):
        np.testing.assert_allclose(traj.q[k], series.q0, rtol=0, atol=1e-12)  # round-off only
        np.testing.assert_allclose(traj.dq[k], 0.0, rtol=0, atol=1e-12)
        np.testing.assert_allclose(traj.ddq[k], 0.0, rtol=0, atol=1e-12)


@pytest.mark.parametrize("kwargs,match", [
    ({"omega_f": -1.0, "periods": 1}, "omega_f"),
    ({"omega_f": 1.0, "periods": 0}, "periods"),
    ({"omega_f": 1.0, "periods": 1.5}, "periods"),
    ({"omega_f": 1.0, "periods": 1, "rate": 5000.0}, "rate"),
    ({"omega_f": 1.0, "periods": 1, "window_s": -2.0}, "window"),
    ({"omega_f": 1.0, "periods": 1, "window_s": 0.01}, "fewer than 4 samples"),
])
def test_timing_validation(kwargs, match):
    with pytest.raises(InputError, match=match):
        Timing(**kwargs)


def test_check_rows_are_every_sample_at_100_hz_and_a_10_ms_grid_at_1_khz():
    from sysid.excitation.window import CHECK_STEP_S, check_rows

    assert check_rows(Timing(1.57, 2, None, 100.0), 5) is None  # the paper's loop: every sample is checked
    timing = Timing(1.57, 2, None, 1000.0)
    rows = check_rows(timing, 5)
    assert rows[0] == 0 and rows[-1] == timing.n_samples - 1  # both rests checked
    steps = np.diff(timing.times()[rows])
    assert steps.max() <= CHECK_STEP_S + 1e-12 and steps[:-1].min() >= CHECK_STEP_S - 1e-12


def test_check_rows_keep_80_samples_per_short_window_and_fast_harmonic():
    from sysid.excitation.window import CHECK_SAMPLES_PER_FEATURE, check_rows

    short = Timing(1.57, 2, 0.2, 1000.0)  # a 0.2 s start window: 80 samples need a 2.5 ms step
    steps = np.diff(short.times()[check_rows(short, 5)])
    assert steps.max() <= 0.2 / CHECK_SAMPLES_PER_FEATURE + 1e-12
    fast = Timing(2 * math.pi, 2, None, 1000.0)  # harmonic 40 of 1 Hz: a 25 ms period, every sample
    assert check_rows(fast, 40) is None


def test_a_1_khz_design_checks_torque_on_its_grid_within_its_smoothness():
    """The grid's torque peak is the dense one's to within the (π/80)²/2 < 0.08 % bound of a
    smooth peak sampled 80 times per period of its fastest harmonic (check_rows)."""
    from sysid.excitation import check_limits, design_excitation
    from sysid.excitation.window import check_rows
    from sysid.model import load_robot

    robot = load_robot("ever6")
    result = design_excitation(robot, "paper", periods=1, rate=1000.0)
    dense = check_limits(robot, result.trajectory)
    rows = check_rows(result.timing, result.series.n_harmonics)
    assert rows is not None and result.limits.ok == dense.ok
    for joint in robot.joints:
        grid, every = result.limits.peaks[joint], dense.peaks[joint]
        assert grid["tau"] <= every["tau"] and grid["tau"] >= every["tau"] * (1 - 8e-4), joint
        assert {k: grid[k] for k in ("q_min", "q_max", "dq", "ddq")} == {k: every[k] for k in ("q_min", "q_max", "dq", "ddq")}
