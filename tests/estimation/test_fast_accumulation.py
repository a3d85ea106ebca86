"""The optimised accumulation (compact regressor, block filter) against the plain path.

The plain path is the original implementation: the whole (W, n, p) regressor, every column
through ``scipy.signal.sosfiltfilt`` (:func:`sysid.signals.lowpass`), dense Gram products.
Both must give the same sums to rounding: relative 1e-11 of each array's largest entry
(measured ~1e-14; the margin covers BLAS summation order and the block recursion).
"""

from __future__ import annotations

import numpy as np
import pytest

from sysid.errors import InputError
from sysid.estimation.accumulate import chunk_normal_equations, dataset_normal_equations
from sysid.estimation.blockfilter import parallel_lowpass
from sysid.model import load_robot
from sysid.regressor import FrictionModel, Regressor
from sysid.regressor.normal_equations import NormalEquations, normal_equations_of
from sysid.signals import Preprocessing, lowpass
from sysid.signals.filtering import edge_pad
from sysid.signals.windows import plan_windows, process_window

from tests.helpers import synthetic_dataset

RTOL = 1e-11


def _plain_chunk(regressor, t, q, dq, tau, spec, dt, window, trim) -> NormalEquations:
    s = process_window(t, q, dq, tau, spec, dt, window, trim)
    y = regressor.matrix(s.q, s.dq, s.ddq)
    known = regressor.known_torque(s.ddq)
    keep = s.keep
    y_raw = y[keep]
    raw = s.tau_raw[keep] - known[keep]
    if spec.torque == "parallel":
        w, n, p = y.shape
        y_fit = lowpass(y.reshape(w, n * p), spec, dt).reshape(w, n, p)[keep]
        fit = s.tau[keep] - lowpass(known, spec, dt)[keep]
    else:
        y_fit = y_raw
        fit = s.tau[keep] - known[keep]
    return normal_equations_of(tuple(regressor.names), tuple(regressor.robot.joints), y_fit, fit, y_raw, raw)


def _assert_same(a: NormalEquations, b: NormalEquations) -> None:
    assert a.n_samples == b.n_samples
    for name in ("yty", "ytt", "ttt", "yty_raw", "ytt_raw", "ttt_raw", "sum_raw"):
        x, y = getattr(a, name), getattr(b, name)
        np.testing.assert_allclose(x, y, rtol=0, atol=RTOL * max(np.max(np.abs(y)), 1e-300), err_msg=name)


@pytest.mark.parametrize("dt", [1e-3, 1e-2, 1.0 / 250])
@pytest.mark.parametrize("width", [40, 301, 2000])
def test_block_filter_equals_sosfiltfilt(dt, width):
    spec = Preprocessing.default_for(dt)
    x = np.cumsum(np.random.default_rng(width).standard_normal((width, 9)), axis=0)
    ref = lowpass(x, spec, dt)
    scale = np.max(np.abs(ref))
    np.testing.assert_allclose(parallel_lowpass(x, spec, dt), ref, rtol=0, atol=1e-13 * scale)
    for keep in (np.arange(3, width, spec.decimate), np.arange(0, width, spec.decimate), np.array([width - 1]),
                 np.array([1, 4, 9]), np.arange(2, width, 3)):
        np.testing.assert_allclose(parallel_lowpass(x, spec, dt, keep), ref[keep], rtol=0, atol=1e-13 * scale)


@pytest.mark.parametrize("groups_of", [1, 2])
def test_block_filter_in_column_groups_is_one_product_over_all_columns(monkeypatch, groups_of):
    """Many columns of a long window are filtered in groups (bounded memory: GROUP_ELEMENTS),
    one or several COLUMN_GROUPs wide: the same bits as one pass over all of them
    (single-threaded BLAS, groups on the 64-column grid), and lowpass to rounding."""
    import sysid.estimation.blockfilter as blockfilter
    from sysid.estimation.blockfilter import COLUMN_GROUP, _block_filter
    from sysid.threads import blas_threads

    spec, dt = Preprocessing.default_for(1e-3), 1e-3
    columns = 2 * COLUMN_GROUP + 22  # two whole groups and a narrow last one, like 310 = 4·64 + 54
    x = np.cumsum(np.random.default_rng(5).standard_normal((3000, columns)), axis=0)
    # this window as if it were long: groups of groups_of·64 columns
    # the kept samples lie 400 samples inside the window (an interior window of a chunked record):
    # its odd extension is the short one (sysid.signals.filtering.edge_pad), and so is the reference's
    pad = _block_filter(spec, dt).min_padlen
    assert edge_pad(spec, dt, 400, 3000 - 1 - 2595) == pad
    monkeypatch.setattr(blockfilter, "GROUP_ELEMENTS", groups_of * COLUMN_GROUP * (3000 + 2 * pad))
    calls = []
    real = blockfilter.SosFilter.filtfilt
    monkeypatch.setattr(blockfilter.SosFilter, "filtfilt", lambda self, v, *a, **kw: calls.append(v.shape[1]) or real(self, v, *a, **kw))
    keep = np.arange(400, 2600, spec.decimate)
    with blas_threads(1):
        grouped = parallel_lowpass(x, spec, dt, keep)
        assert calls == [groups_of * COLUMN_GROUP] * (2 // groups_of) + [columns % (groups_of * COLUMN_GROUP)]
        whole = _block_filter(spec, dt).filtfilt(x, int(keep[0]), spec.decimate, pad)[: len(keep)]
    assert np.array_equal(grouped, whole)
    ref = lowpass(x, spec, dt, pad)[keep]
    np.testing.assert_allclose(grouped, ref, rtol=0, atol=1e-13 * np.max(np.abs(ref)))  # as the test above


def test_block_filter_refuses_too_short_input_like_lowpass():
    spec = Preprocessing.default_for(1e-3)
    with pytest.raises(InputError, match="too few to filter"):
        parallel_lowpass(np.zeros((10, 2)), spec, 1e-3)


@pytest.mark.parametrize("torque", ["parallel", "direct", "none"])
@pytest.mark.parametrize("velocity", ["differentiate", "measured"])
def test_chunk_equals_plain_path(torque, velocity):
    robot = load_robot("ever6", joints=[])
    reg = Regressor(robot, FrictionModel.uniform(robot.joints, ("fv", "fc", "fo")))
    dt = 1e-3
    ds = synthetic_dataset(robot, reg.nominal(), seconds=3.0, dt=dt, seed=2, friction=reg.friction)
    spec = Preprocessing(cutoff_hz=40.0, decimate=5, velocity=velocity, torque=torque)
    trim = spec.trim_samples(dt)
    for window in plan_windows(ds.n_samples, dt, spec, chunk=1200)[:2]:  # the first touches the record's edge
        sl = slice(window.lo, window.hi)
        args = (ds.t[sl], ds.q[sl], ds.dq[sl], ds.tau[sl], spec, dt, window, trim)
        _assert_same(chunk_normal_equations(reg, *args), _plain_chunk(reg, *args))


def test_dataset_equals_plain_path_with_armature_column_at_100hz(ever6):
    reg = Regressor(ever6, FrictionModel.uniform(ever6.joints, ("fv", "fc", "Ia")))
    dt = 0.01
    ds = synthetic_dataset(ever6, reg.nominal(), seconds=30.0, dt=dt, seed=4, friction=reg.friction)
    spec = Preprocessing.default_for(dt)
    trim = spec.trim_samples(dt)
    plain = NormalEquations.zeros(reg.names, ever6.joints)
    for w in plan_windows(ds.n_samples, dt, spec, chunk=700):
        sl = slice(w.lo, w.hi)
        plain = plain + _plain_chunk(reg, ds.t[sl], ds.q[sl], ds.dq[sl], ds.tau[sl], spec, dt, w, trim)
    _assert_same(dataset_normal_equations(reg, ds, spec, dt, chunk=700), plain)
