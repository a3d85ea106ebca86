"""Fractional-sample delays (sysid.signals.delay) and their place in the preprocessing."""

from __future__ import annotations

import numpy as np
import pytest

from sysid.errors import InputError
from sysid.signals import Preprocessing, Window, process_window
from sysid.signals.delay import delay_signal, lagrange_weights


def test_whole_sample_delays_are_exact_shifts():
    x = np.arange(10.0) ** 2
    np.testing.assert_array_equal(delay_signal(x, 2.0)[2:], x[:-2])
    np.testing.assert_array_equal(delay_signal(x, -3.0)[:-3], x[3:])
    assert delay_signal(x, 2.0)[0] == x[0]  # before the first sample: the first sample held
    assert delay_signal(x, 0.0) is not None and np.array_equal(delay_signal(x, 0.0), x)


@pytest.mark.parametrize("samples", [0.2, 0.5, -0.3, 1.7, -2.25])
def test_fractional_delay_of_a_slow_sine(samples):
    """A 2 Hz sine at 100 Hz delayed by a fraction of a sample: the cubic interpolation's error is
    below u(1-u)(1+u)(2-u)/24 (ω dt)^4 <= 6e-6 of the amplitude (linear interpolation: 2e-3)."""
    dt, w = 0.01, 2 * np.pi * 2.0
    t = np.arange(0.0, 2.0, dt)
    x = np.column_stack([np.sin(w * t), 3.0 * np.cos(w * t)])
    y = delay_signal(x, samples)
    inner = slice(4, -4)  # away from the held edges
    expected = np.column_stack([np.sin(w * (t - samples * dt)), 3.0 * np.cos(w * (t - samples * dt))])
    bound = 0.5625 / 24 * (w * dt) ** 4
    assert bound < 6e-6
    err = np.abs(y[inner] - expected[inner]).max(axis=0) / np.array([1.0, 3.0])  # relative to each amplitude
    assert np.all(err <= bound * 1.0001), (err, bound)


def test_lagrange_weights_reproduce_cubics():
    for u in (0.0, 0.3, 0.99):
        w = lagrange_weights(u)
        for power in range(4):  # exact for polynomials up to degree 3, sampled at -1, 0, 1, 2
            assert w @ (np.array([-1.0, 0.0, 1.0, 2.0]) ** power) == pytest.approx(u**power, abs=1e-14)


def test_delay_refuses_non_finite_and_too_long():
    with pytest.raises(InputError):
        delay_signal(np.zeros(4), float("nan"))
    with pytest.raises(InputError, match="--delay"):
        Preprocessing(cutoff_hz=20.0, delay_s=0.5)


def test_process_window_delays_the_kinematics_not_the_torque():
    """With delay_s the filtered states are those of q(t - d); the torque (and its noise) is the same."""
    dt, d = 0.01, 0.002
    t = np.arange(0.0, 6.0, dt)
    w = 2 * np.pi * 0.5
    q = np.sin(w * t)[:, None]
    tau = np.random.default_rng(0).standard_normal((t.size, 1))
    window = Window(0, t.size, 100, t.size - 100)
    plain = process_window(t, q, None, tau, Preprocessing(cutoff_hz=20.0), dt, window, 100)
    shifted = process_window(t, q, None, tau, Preprocessing(cutoff_hz=20.0, delay_s=d), dt, window, 100)
    np.testing.assert_array_equal(shifted.tau, plain.tau)
    np.testing.assert_array_equal(shifted.tau_raw, plain.tau_raw)
    keep = plain.keep
    delayed = process_window(t, np.sin(w * (t - d))[:, None], None, tau, Preprocessing(cutoff_hz=20.0), dt, window,
                             100)
    # the delay commutes with the (linear, time-invariant) filter and differences: equal to the
    # interpolation's error on a 0.5 Hz sine, (ω dt)^4 / 40 ~ 2.5e-9, times the derivatives' ω
    np.testing.assert_allclose(shifted.q[keep], delayed.q[keep], atol=1e-8)
    np.testing.assert_allclose(shifted.dq[keep], delayed.dq[keep], atol=1e-8 * w)
    np.testing.assert_allclose(shifted.ddq[keep], delayed.ddq[keep], atol=1e-8 * w * w)
