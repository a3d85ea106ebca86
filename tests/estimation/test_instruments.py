"""The closed-loop methods' sums (sysid.estimation.instruments): identities that pin the algebra."""

from __future__ import annotations

import numpy as np
import pytest

from sysid.estimation.instruments import (Processed, cross_sums, iv_normal_equations, measured_normal_equations,
                                          output_error, simulated_normal_equations, torque_change)
from sysid.regressor import Regressor
from tests.helpers import smooth_motion


@pytest.fixture(scope="module")
def samples(ever6):
    """A regressor and two compact regressors of different motions (600 samples)."""
    reg = Regressor(ever6)
    rng = np.random.default_rng(0)
    out = []
    for seed in (1, 2):
        _, q, dq, ddq = smooth_motion(ever6, 6.0, 0.01, seed)
        z = reg.compact(q, dq, ddq)
        tau = reg.torque(q, dq, ddq, reg.nominal()) + 0.05 * rng.standard_normal(q.shape)
        known = reg.known_torque(ddq)
        out.append(Processed(z, known, tau, z, known, tau))
    return reg, out


def test_cross_sums_match_the_expanded_regressor(samples):
    reg, (a, b) = samples
    ab, at = cross_sums(reg, a.z_fit, b.z_fit, a.tau_fit)
    ya, yb = reg.expand(a.z_fit), reg.expand(b.z_fit)
    # rounding only: the compact product and the full one sum the same 600 terms
    np.testing.assert_allclose(ab, np.einsum("kjp,kjq->jpq", ya, yb), rtol=1e-10, atol=1e-9)
    np.testing.assert_allclose(at, np.einsum("kjp,kj->jp", ya, a.tau_fit), rtol=1e-10, atol=1e-9)


def test_iv_with_the_regressor_as_its_own_instrument_is_least_squares(samples):
    reg, (a, _) = samples
    iv = iv_normal_equations(reg, [a], [a])
    ols = measured_normal_equations(reg, a)
    phi = reg.nominal() * 1.1
    # Z = Y makes C the projector onto the identifiable directions: the same residual for any φ
    # (1e-7 relative: the pseudo-inverse of the rank-deficient Gram at rcond 1e-12)
    np.testing.assert_allclose(iv.ssr(phi).sum(), ols.ssr(phi).sum(), rtol=1e-7)
    np.testing.assert_array_equal(iv.yty_raw, ols.yty_raw)  # scored on the measured regressor


def test_iv_minimiser_solves_the_instrument_equations(samples):
    reg, (a, b) = samples
    iv = iv_normal_equations(reg, [a], [b])
    base = reg.base  # the minimiser solves Zᵀ(τ − Yφ) = 0 on the base columns (the others are combinations)
    h, g, _ = iv.weighted()
    phi = np.linalg.lstsq(h, g, rcond=1e-12)[0]
    ab, at = cross_sums(reg, b.z_fit, a.z_fit, a.tau_fit - a.known_fit)
    resid = at.sum(0) - ab.sum(0) @ phi
    scale = np.abs(at.sum(0)).max()
    assert np.abs(resid[base.base_index]).max() < 1e-6 * scale  # lstsq rounding of a condition ~1e6 system


def test_didim_cost_is_the_step_residual_at_its_own_simulation(samples):
    reg, (a, b) = samples
    ne = simulated_normal_equations(reg, [a], [b])
    phi = reg.nominal()
    # J(φ) with Z(φ) = the simulated regressor equals the fit set's SSR of the DIDIM sums
    np.testing.assert_allclose(output_error(reg, [a], [b], phi), ne.ssr(phi).sum(), rtol=1e-8)


def test_torque_change_is_relative_and_zero_for_the_same_estimate(samples):
    reg, (a, _) = samples
    ne = measured_normal_equations(reg, a)
    phi = reg.nominal()
    assert torque_change(ne, phi, phi) == 0.0
    assert torque_change(ne, 1.02 * phi, phi) == pytest.approx(0.02, rel=1e-9)
