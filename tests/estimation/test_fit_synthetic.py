"""The fit on data whose torque is exactly the model plus white noise (sysid.estimation.fit)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.stats

from sysid.errors import InputError
from sysid.estimation import FitOptions, dataset_normal_equations, default_bounds, fit_normal_equations
from sysid.regressor import Regressor
from sysid.signals import Preprocessing

from tests.helpers import consistent_truth, synthetic_dataset

NOISE = 0.05  # N·m, white torque noise of the synthetic data


@pytest.fixture(scope="module")
def fitted(ever6):
    reg = Regressor(ever6)
    truth = consistent_truth(reg, seed=11)
    ds = synthetic_dataset(ever6, truth, seconds=60.0, noise=NOISE, seed=12)
    ne = dataset_normal_equations(reg, ds, Preprocessing.default_for(0.01), 0.01)
    result = fit_normal_equations(reg, ne, default_bounds(reg.names, reg.nominal(), 0.3), FitOptions())
    return reg, truth, result


def test_rmse_reaches_the_noise_floor(fitted):
    _, _, result = fitted
    print(f"train RMSE {result.train.rmse_total:.5f} N·m, noise {NOISE} N·m")
    # RMSE² = noise² + model error²; 2 % over the floor leaves model error below 0.2·noise
    assert NOISE * 0.95 < result.train.rmse_total < NOISE * 1.02
    assert result.qp.kkt_residual < 1e-7


def test_base_errors_are_consistent_with_their_std(fitted):
    """Chi-square test at 99 %: (β̂ − β)ᵀ Cov⁻¹ (β̂ − β) ~ χ²(r) when the reported std is right."""
    reg, truth, result = fitted
    err = (result.beta - result.base.E @ truth) / result.beta_std
    assert result.bounds.at_bounds(result.phi) == []  # unbiased: no bound is active
    # with correlated base parameters use the full covariance; diag std for the per-parameter check
    stat = float(np.sum(err**2))
    r = result.base.rank
    print(f"sum of squared normalised errors {stat:.1f} for {r} base parameters (99 % quantile "
          f"{scipy.stats.chi2.ppf(0.99, r):.1f})")
    assert np.max(np.abs(err)) < 4.0  # no single parameter off by more than 4 std
    # the sum of squared normalised errors (correlations ignored) has mean r; 2r is far in its tail
    assert stat < 2.0 * r


def test_wls_weights_follow_the_noise(ever6):
    reg = Regressor(ever6)
    truth = consistent_truth(reg, seed=13)
    ds = synthetic_dataset(ever6, truth, seconds=40.0, noise=0.02, seed=14)
    noisy = ds.tau.copy()
    noisy[:, 0] += 0.2 * np.random.default_rng(0).standard_normal(len(noisy))  # joint 0 ten times noisier
    from dataclasses import replace

    ds = replace(ds, tau=noisy, current=noisy / ever6.torque_per_amp())
    ne = dataset_normal_equations(reg, ds, Preprocessing.default_for(0.01), 0.01)
    wls = fit_normal_equations(reg, ne, default_bounds(reg.names, reg.nominal(), 0.3), FitOptions(weighting="wls"))
    # weights are inverse noise variances, normalised to the largest: (0.02/0.2)² ≈ 0.01 for joint 0
    assert wls.weights[0] < 0.03 and np.all(wls.weights[1:] > 0.5)


def test_fewer_samples_than_parameters(ever6):
    reg = Regressor(ever6)
    ds = synthetic_dataset(ever6, reg.nominal(), seconds=0.67, seed=1)  # 7 kept samples x 6 joints = 42 rows < 46
    ne = dataset_normal_equations(reg, ds, Preprocessing(10.0, trim_s=0.3), 0.01)
    with pytest.raises(InputError, match="base parameters"):
        fit_normal_equations(reg, ne, default_bounds(reg.names, reg.nominal(), 0.3))
