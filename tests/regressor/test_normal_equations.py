"""Streamed normal equations equal the stacked least-squares problem (sysid.regressor.normal_equations)."""

from __future__ import annotations

import numpy as np

from sysid.estimation import dataset_normal_equations
from sysid.regressor import Regressor
from sysid.regressor.normal_equations import NormalEquations, normal_equations_of
from sysid.signals import Preprocessing

from tests.helpers import synthetic_dataset


def test_sums_are_additive_and_give_the_stacked_solution(ever6):
    reg = Regressor(ever6)
    rng = np.random.default_rng(0)
    y = rng.standard_normal((300, ever6.dof, reg.n_params))
    tau = rng.standard_normal((300, ever6.dof))
    whole = normal_equations_of(reg.names, ever6.joints, y, tau, y, tau)
    parts = NormalEquations.zeros(reg.names, ever6.joints)
    for k in range(0, 300, 70):
        parts = parts + normal_equations_of(reg.names, ever6.joints, y[k:k + 70], tau[k:k + 70], y[k:k + 70],
                                            tau[k:k + 70])
    a, b, _ = parts.weighted()
    a0, b0, _ = whole.weighted()
    np.testing.assert_allclose(a, a0, rtol=1e-12, atol=1e-9)  # summation order only
    np.testing.assert_allclose(b, b0, rtol=1e-12, atol=1e-9)
    # the normal-equation solution equals least squares on the stacked rows (on a full-rank subset)
    cols = np.arange(20)
    stacked = y.reshape(-1, reg.n_params)[:, cols]
    x_ls = np.linalg.lstsq(stacked, tau.ravel(), rcond=None)[0]
    x_ne = np.linalg.solve(a[np.ix_(cols, cols)], b[cols])
    np.testing.assert_allclose(x_ne, x_ls, rtol=1e-9, atol=1e-12)  # conditioning of a 20-column random problem
    # residuals from the sums equal residuals computed from the rows
    phi = rng.standard_normal(reg.n_params)
    direct = np.sum((tau - y @ phi) ** 2, axis=0)
    np.testing.assert_allclose(parts.ssr(phi), direct, rtol=1e-9)


def test_chunked_accumulation_equals_one_window_and_workers(ever6):
    reg = Regressor(ever6)
    ds = synthetic_dataset(ever6, reg.nominal(), seconds=30.0, seed=2)
    spec = Preprocessing.default_for(0.01)
    one = dataset_normal_equations(reg, ds, spec, 0.01, chunk=10**9)
    many = dataset_normal_equations(reg, ds, spec, 0.01, chunk=700)
    pooled = dataset_normal_equations(reg, ds, spec, 0.01, chunk=700, workers=2)
    assert one.n_samples == many.n_samples == pooled.n_samples
    for other in (many, pooled):
        for key in ("yty", "ytt", "ttt", "yty_raw", "ytt_raw", "ttt_raw"):
            ref = getattr(one, key)
            # windows overlap by the filter's 1e-12 settle margin; the rest is summation order
            np.testing.assert_allclose(getattr(other, key), ref, rtol=1e-8, atol=1e-8 * np.max(np.abs(ref)))


def test_streamed_blocks_equal_the_whole_record(ever6, tmp_path):
    """Blocks of any size (here 777 samples, and a file read back in 500-sample chunks) give the
    same sums as the record in one piece: windows and their margins do not depend on blocks."""
    from sysid.dataset import iter_dataset_chunks, write_dataset

    reg = Regressor(ever6)
    ds = synthetic_dataset(ever6, reg.nominal(), seconds=25.0, seed=6)
    spec = Preprocessing.default_for(0.01)
    whole = dataset_normal_equations(reg, ds, spec, 0.01, chunk=600)
    pieces = [ds.slice_time(k * 7.77, (k + 1) * 7.77) for k in range(4)]
    assert sum(p.n_samples for p in pieces) == ds.n_samples
    streamed = dataset_normal_equations(reg, iter(pieces), spec, 0.01, chunk=600)
    write_dataset(ds, tmp_path / "run.mcap")
    from_file = dataset_normal_equations(reg, iter_dataset_chunks(tmp_path / "run.mcap", 500), spec, 0.01, chunk=600)
    for other in (streamed, from_file):
        assert other.n_samples == whole.n_samples
        for key in ("yty", "ytt", "ttt", "yty_raw", "ytt_raw", "ttt_raw"):
            ref = getattr(whole, key)
            # identical windows; the only difference is the order of floating-point sums
            np.testing.assert_allclose(getattr(other, key), ref, rtol=1e-10, atol=1e-10 * np.max(np.abs(ref)))


def test_pooled_sums_score_like_the_rows(ever6):
    """Pooled over joints, the sums give the same total residual, totals and column selection to
    rounding (they are summed in another order), as one row, and add like the rows."""
    from sysid.regressor.normal_equations import POOLED

    reg = Regressor(ever6)
    ds = synthetic_dataset(ever6, reg.nominal(), seconds=6.0, seed=8)
    spec = Preprocessing.default_for(0.01)
    parts: list = []
    dataset_normal_equations(reg, ds, spec, 0.01, chunk=200, parts=parts)
    rows = parts[0] + parts[1]
    pooled = parts[0].pooled() + parts[1].pooled()
    assert pooled.joints == (POOLED,) and pooled.yty.shape == (1, len(reg.names), len(reg.names))
    assert pooled.n_samples == rows.n_samples
    phi = reg.nominal() * 1.1
    for raw in (False, True):
        # one sum of squares of ~1e3 N²m², summed in another order: relative 1e-12
        np.testing.assert_allclose(pooled.ssr(phi, raw).sum(), rows.ssr(phi, raw).sum(), rtol=1e-12)
    for got, ref in zip(pooled.weighted(), rows.weighted()):
        np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12 * np.max(np.abs(ref)))
    names = reg.names[:10]
    np.testing.assert_allclose(pooled.select(names).yty[0], rows.select(names).weighted()[0], rtol=1e-12,
                               atol=1e-12 * np.max(np.abs(rows.yty)))


def test_ssr_of_many_parameter_vectors_is_each_ones_ssr(ever6):
    """ssr_many (cross-validation scores every prior weight of a fold at once) equals ssr row by
    row, fitted and raw, to rounding of the summation order."""
    reg = Regressor(ever6)
    rng = np.random.default_rng(3)
    y = rng.standard_normal((200, ever6.dof, reg.n_params))
    tau = rng.standard_normal((200, ever6.dof))
    ne = normal_equations_of(reg.names, ever6.joints, y, tau, 0.5 * y, tau + 0.1)
    phis = rng.standard_normal((5, reg.n_params))
    for raw in (False, True):
        many = ne.ssr_many(phis, raw=raw)
        one = np.stack([ne.ssr(phi, raw=raw) for phi in phis])
        assert many.shape == (5, ever6.dof)
        np.testing.assert_allclose(many, one, rtol=1e-12)  # each residual is O(1e2): summation order only
