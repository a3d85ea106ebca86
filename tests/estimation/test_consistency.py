"""Pseudo-inertia checks and the LMI-consistent fit (sysid.estimation.consistency)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from hypothesis import given, settings
from hypothesis import strategies as st

from sysid.estimation import FitOptions, dataset_normal_equations, default_bounds, fit_normal_equations
from sysid.estimation.consistency import _theta_of_phi, link_consistency, pseudo_inertia
from sysid.regressor import Regressor
from sysid.signals import Preprocessing

from tests.helpers import random_rotation, synthetic_dataset


@settings(max_examples=40, derandomize=True, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_pseudo_inertia_of_a_real_body_is_positive_definite(seed):
    rng = np.random.default_rng(seed)
    a, b = rng.uniform(0.01, 1, 2)
    c = rng.uniform(abs(a - b) + 1e-3, a + b - 1e-3)
    rot = random_rotation(rng)
    inertia = pin.Inertia(rng.uniform(0.1, 5), rng.uniform(-1, 1, 3), rot @ np.diag([a, b, c]) @ rot.T)
    phi = inertia.toDynamicParameters()
    assert np.linalg.eigvalsh(pseudo_inertia(phi)).min() > 0
    # the log-Cholesky coordinates exist and are finite for every consistent link
    assert np.all(np.isfinite(_theta_of_phi(phi)))
    # triangle inequality broken (c > a + b): not a body, and the check says so
    bad = pin.Inertia(1.0, np.zeros(3), np.diag([a, b, a + b + 0.5])).toDynamicParameters()
    assert not link_consistency(("x",), bad)[0].consistent


def test_lmi_fit_makes_every_link_consistent(ever6):
    reg = Regressor(ever6)
    rng = np.random.default_rng(3)
    phi = reg.nominal().copy()
    phi[: reg.n_inertial] *= 1 + 0.15 * rng.standard_normal(reg.n_inertial)  # an inconsistent "truth"
    ds = synthetic_dataset(ever6, phi, seconds=30.0, seed=5)
    ne = dataset_normal_equations(reg, ds, Preprocessing.default_for(0.01), 0.01)
    bounds = default_bounds(reg.names, reg.nominal(), 0.3)
    plain = fit_normal_equations(reg, ne, bounds, FitOptions())
    lmi = fit_normal_equations(reg, ne, bounds, FitOptions(consistency="lmi"))
    assert not plain.physically_consistent  # the data pull some links outside the physical set
    assert lmi.physically_consistent and all(c.consistent for c in lmi.consistency)
    cost = lmi.consistency_cost
    # enforcing consistency can only cost training RMSE (up to ipopt's tolerance), and reports how much
    assert cost["rmse_increase"] >= -1e-6 and cost["rmse_total_lmi"] == lmi.train.rmse_total
    assert np.all(lmi.phi >= bounds.lower - 1e-7) and np.all(lmi.phi <= bounds.upper + 1e-7)
