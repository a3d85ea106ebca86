"""Zero-phase filtering, defaults and chunked windows (sysid.signals)."""

from __future__ import annotations

import numpy as np
import pytest

from sysid.errors import InputError
from sysid.signals import Preprocessing, lowpass, plan_windows, process_window, settle_samples


def test_defaults_for_the_two_rates():
    assert Preprocessing.default_for(0.01) == Preprocessing(cutoff_hz=20.0, order=4, decimate=1)
    assert Preprocessing.default_for(0.001) == Preprocessing(cutoff_hz=40.0, order=4, decimate=5)
    spec = Preprocessing.default_for(0.008)  # seed 001's 8 ms
    assert spec.cutoff_hz < 0.5 / 0.008 and spec.decimate >= 1


def test_zero_phase_keeps_a_slow_sine_in_place():
    dt = 0.01
    t = np.arange(0, 20, dt)
    x = np.sin(2 * np.pi * 0.5 * t)[:, None]
    spec = Preprocessing(10.0)
    core = slice(200, -200)
    # 0.5 Hz is far inside the 10 Hz pass band: zero phase means no delay, and the squared
    # order-4 Butterworth gain there is 1/(1 + (0.5/10)^8) = 1 - 4e-11
    np.testing.assert_allclose(lowpass(x, spec, dt)[core], x[core], atol=1e-6)
    noise = np.random.default_rng(0).standard_normal((t.size, 1))
    # white noise keeps about cut-off / Nyquist = 10/50 of its variance (0.2; 0.3 allows the tail)
    assert np.var(lowpass(noise, spec, dt)[core]) < 0.3 * np.var(noise)


def test_bad_settings():
    with pytest.raises(InputError, match="Nyquist"):
        Preprocessing(60.0).check_rate(0.01)
    with pytest.raises(InputError, match="too few"):
        lowpass(np.zeros((10, 2)), Preprocessing(10.0), 0.01)
    with pytest.raises(InputError, match="velocity"):
        Preprocessing(10.0, velocity="guess")


@pytest.mark.parametrize("decimate,torque", [(1, "parallel"), (3, "direct"), (5, "none")])
def test_chunked_windows_equal_the_whole_record(decimate, torque):
    """Windows with a settle-length margin reproduce whole-record processing."""
    dt = 0.001
    rng = np.random.default_rng(1)
    n_samples = 9000
    t = np.arange(n_samples) * dt
    q = np.cumsum(rng.standard_normal((n_samples, 2)), axis=0) * 1e-3
    tau = rng.standard_normal((n_samples, 2))
    spec = Preprocessing(20.0, decimate=decimate, torque=torque)
    whole = plan_windows(n_samples, dt, spec, chunk=10**9)
    assert len(whole) == 1
    ref = process_window(t, q, None, tau, spec, dt, whole[0], spec.trim_samples(dt))
    parts = [process_window(t[w.lo:w.hi], q[w.lo:w.hi], None, tau[w.lo:w.hi], spec, dt, w, spec.trim_samples(dt))
             for w in plan_windows(n_samples, dt, spec, chunk=1000)]
    for name in ("t", "q", "dq", "ddq", "tau", "tau_raw"):
        chunked = np.concatenate([getattr(p, name)[p.keep] for p in parts])
        full = getattr(ref, name)[ref.keep]
        scale = np.max(np.abs(full))
        # the margin is sized for a 1e-12 residual of the impulse response; round-off is ~1e-15
        np.testing.assert_allclose(chunked, full, rtol=0, atol=1e-9 * scale, err_msg=name)
    assert settle_samples(spec, dt) > 0


def test_record_shorter_than_its_trim_is_refused():
    spec = Preprocessing(10.0)
    with pytest.raises(InputError, match="shorter than"):
        plan_windows(20, 0.01, spec)


@pytest.mark.parametrize("cutoff, dt, order", [(20.0, 0.01, 4), (5.0, 0.01, 2), (40.0, 0.001, 4)])
def test_noise_pass_fraction_is_what_the_filter_keeps_of_white_noise(cutoff, dt, order):
    from sysid.signals.filtering import noise_pass_fraction

    spec = Preprocessing(cutoff_hz=cutoff, order=order)
    x = np.random.default_rng(1).standard_normal((100_000, 1))
    kept = float(np.var(lowpass(x, spec, dt)[2000:-2000]))
    # the filtered noise is correlated over ~1/(2 fc) s: 1e5 samples hold ~1e4 independent ones at the
    # lowest cut-off (5 Hz of a 50 Hz band), so the variance is known to sqrt(2/1e4) = 1.4 %; 5 % is 3.5σ
    assert kept == pytest.approx(noise_pass_fraction(spec, dt), rel=0.05)
