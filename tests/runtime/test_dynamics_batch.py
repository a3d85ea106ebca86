"""The batched momentum terms (vectorised over samples) against the per-sample pinocchio calls."""

from __future__ import annotations

import numpy as np
import pytest

import sysid.runtime.dynamics as dynamics
from sysid.model import load_robot, robot_from_urdf
from sysid.regressor import Regressor
from sysid.regressor.base import random_states
from sysid.runtime.dynamics import nominal_dynamics

from tests.helpers import random_chain_urdf


def _robots():
    yield "ever6 all 12", load_robot("ever6", joints=[])
    yield "ever6 default", load_robot("ever6")
    yield "vsa_torso", load_robot("vsa_torso")
    yield "random chain", robot_from_urdf(random_chain_urdf(6, seed=8))


@pytest.mark.parametrize("case", list(_robots()), ids=lambda c: c[0])
def test_batch_equals_per_sample_calls(case):
    _, robot = case
    model = nominal_dynamics(robot)
    q, dq, _ = random_states(Regressor(robot), 2500, seed=9)  # more than one vectorised block
    p, h = model.momentum_terms_batch(q, dq)
    ref = [model.momentum_terms(q[k], dq[k]) for k in range(len(q))]
    p_ref, h_ref = np.array([r[0] for r in ref]), np.array([r[1] for r in ref])
    # different summation order only: measured ~1e-15 relative to the largest term
    np.testing.assert_allclose(p, p_ref, rtol=0, atol=1e-12 * np.max(np.abs(p_ref)))
    np.testing.assert_allclose(h, h_ref, rtol=0, atol=1e-12 * np.max(np.abs(h_ref)))


def test_other_joint_types_fall_back_to_pinocchio(monkeypatch):
    model = nominal_dynamics(load_robot("ever6"))
    q, dq, _ = random_states(Regressor(load_robot("ever6")), 30, seed=1)
    monkeypatch.setattr(dynamics, "_chain", lambda m: None)
    p, h = model.momentum_terms_batch(q, dq)
    for k in (0, 29):
        pk, hk = model.momentum_terms(q[k], dq[k])
        assert np.array_equal(p[k], pk) and np.array_equal(h[k], hk)
