"""sysid.signals.iir against scipy.signal, the implementation it replaces at run time.

scipy is a dependency (linalg, optimize, interpolate) and is imported here, in the tests only:
every function is checked against the one of ``scipy.signal`` it stands for.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal as ss
from hypothesis import given, settings
from hypothesis import strategies as st

from sysid.signals.iir import SosFilter, butter_lowpass_sos, cached_filter, sos_poles, sosfiltfilt


@pytest.mark.parametrize("order", range(1, 11))
def test_butterworth_sections_equal_scipys(order: int) -> None:
    for cutoff in np.geomspace(0.05, 499.5, 40):
        ours = butter_lowpass_sos(order, cutoff, 1000.0)
        theirs = ss.butter(order, cutoff, fs=1000.0, output="sos")
        # Same sections in the same order (same zeros per section, same gain on the first):
        assert ours.shape == theirs.shape and np.array_equal(ours != 0, theirs != 0), (order, cutoff)
        nz = theirs != 0
        # The same arithmetic as scipy's up to the order of a few products: measured 4.4e-16
        # relative at worst over orders 1-20 and 300 cut-offs; 1e-13 leaves room for another libm.
        np.testing.assert_allclose(ours[nz], theirs[nz], rtol=1e-13, atol=0)


def test_unit_dc_gain_and_poles() -> None:
    sos = butter_lowpass_sos(5, 12.0, 200.0)
    b, a = sos[:, :3].sum(axis=1), sos[:, 3:].sum(axis=1)
    assert np.prod(b / a) == pytest.approx(1.0, rel=1e-12)  # H(z=1) = 1: a low-pass passes DC
    np.testing.assert_allclose(np.sort(np.abs(sos_poles(sos))), np.sort(np.abs(ss.sos2zpk(sos)[1])), rtol=1e-12,
                               atol=1e-15)


@pytest.mark.parametrize("bad", [(0, 10.0, 100.0), (4, 0.0, 100.0), (4, 50.0, 100.0), (2.5, 10.0, 100.0)])
def test_bad_designs_are_refused(bad) -> None:
    with pytest.raises(ValueError):
        butter_lowpass_sos(*bad)


@settings(max_examples=25, deadline=None, derandomize=True)
@given(order=st.integers(1, 8), ratio=st.floats(0.005, 0.45), n=st.integers(60, 700), cols=st.integers(1, 5),
       block=st.sampled_from([4, 16, 32, 64]), seed=st.integers(0, 2**16))
def test_filtfilt_and_lfilter_equal_scipys(order, ratio, n, cols, block, seed) -> None:
    sos = butter_lowpass_sos(order, ratio * 100.0, 100.0)
    f = SosFilter.build(sos, block)
    if n <= f.min_padlen:
        return
    x = np.random.default_rng(seed).normal(size=(n, cols)).cumsum(axis=0)
    scale = np.max(np.abs(x))
    np.testing.assert_allclose(f.zi, ss.sosfilt_zi(sos).ravel(), rtol=1e-9, atol=1e-12)
    # Rounding of two different evaluation orders of the same recursion: measured <= 1e-14 of
    # the signal's scale for these orders (slow poles amplify it); 1e-10 is far below any use.
    np.testing.assert_allclose(f.filtfilt(x), ss.sosfiltfilt(sos, x, axis=0, padlen=f.pad(n)), rtol=0,
                               atol=1e-10 * scale)
    np.testing.assert_allclose(f.lfilter(x), ss.sosfilt(sos, x, axis=0), rtol=0, atol=1e-10 * scale)
    zi = np.random.default_rng(seed + 1).normal(size=(len(sos), 2, cols))
    expected = ss.sosfilt(sos, x, axis=0, zi=zi)[0]
    # a random initial state of a slow high-order cascade rings up to 3e5 (order 7 at 3 % of the rate):
    # the rounding is relative to the output's scale (measured 2e-15 of it there), not the input's
    np.testing.assert_allclose(f.lfilter(x, zi.reshape(-1, cols)), expected, rtol=0,
                               atol=1e-10 * max(scale, 1.0, np.abs(expected).max()))


def test_decimated_filtfilt_is_the_full_one_subsampled() -> None:
    sos = butter_lowpass_sos(4, 40.0, 1000.0)
    x = np.random.default_rng(3).normal(size=(2000, 3))
    f = cached_filter(sos, 20)
    np.testing.assert_allclose(f.filtfilt(x, 7, 5), f.filtfilt(x)[7::5], rtol=0, atol=1e-13)


def test_sosfiltfilt_keeps_shape_and_refuses_short_records() -> None:
    sos = butter_lowpass_sos(4, 10.0, 100.0)
    x = np.random.default_rng(0).normal(size=(300, 2, 3))
    y = sosfiltfilt(sos, x)
    assert y.shape == x.shape
    np.testing.assert_allclose(y, ss.sosfiltfilt(sos, x, axis=0, padlen=cached_filter(sos).pad(300)), atol=1e-12)
    with pytest.raises(ValueError, match="too few"):
        sosfiltfilt(sos, x[:15])  # scipy's default padding 3 × (2·2 + 1) = 15
    sosfiltfilt(sos, x[:16])  # longer than that: the odd extension shrinks to the record


def test_the_odd_extension_lasts_the_filters_decay_to_1e_3() -> None:
    """The padding is as long as the slowest pole takes to fall to PAD_RESIDUAL (never shorter than
    scipy's default), so the initial state's transient is gone before the first sample: a slow ramp
    (a smooth signal) comes out of the zero-phase filter unchanged to 1e-3 of its edge state even at
    its first sample, where scipy's 15-sample default leaves a transient of the filter's whole size."""
    from sysid.signals.iir import PAD_RESIDUAL

    sos = butter_lowpass_sos(4, 5.0, 1000.0)
    f = cached_filter(sos)
    radius = np.max(np.abs(sos_poles(sos)))
    assert radius ** (f.padlen - 1) <= PAD_RESIDUAL < radius ** (f.padlen - 2) and f.padlen > f.min_padlen
    t = np.arange(3000) / 1000.0
    x = (1.0 + 0.3 * t)[:, None]
    ours = np.abs(f.filtfilt(x) - x).max()
    default = np.abs(ss.sosfiltfilt(sos, x, axis=0) - x).max()
    assert ours <= 1e-3 * 0.3 < default  # 0.3: the ramp's change over one second, its scale near the edge
