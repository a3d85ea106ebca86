"""The true robot: physically consistent, within the stated ranges, reproducible from its seed."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sysid.acquisition import (
    DEFAULT_TRUTH_SEED,
    TrueRobot,
    TruthPerturbation,
    draw_true_robot,
    physically_consistent,
)
from sysid.errors import InputError, ModelError
from sysid.model.physical import pseudo_inertia
from sysid.regressor import Regressor, coulomb_shape, random_states


def _inertia_spread(phi: np.ndarray) -> float:
    """λ_max - λ_min of the rotational inertia about the COM [kg·m²]."""
    lam = np.linalg.eigvalsh(pin.Inertia.FromDynamicParameters(phi).inertia)
    return float(lam[-1] - lam[0])


def _check_truth(robot, seed: int, pert: TruthPerturbation) -> None:
    truth = draw_true_robot(robot, seed, pert)
    reg = Regressor(robot)
    nominal = reg.nominal()
    phi = truth.parameters
    r = pert.inertial
    delta_axes = 2.0 * math.sin(math.radians(pert.axis_deg) / 2.0)
    for k in range(robot.dof):
        nom, new = nominal[10 * k: 10 * k + 10], phi[10 * k: 10 * k + 10]
        # physically consistent: pseudo-inertia positive definite ...
        eig = np.linalg.eigvalsh(pseudo_inertia(new))
        assert eig[0] > 0.0 and physically_consistent(new)
        # ... hence mass > 0 and strict triangle inequalities of the principal moments about the COM
        lam = np.linalg.eigvalsh(pin.Inertia.FromDynamicParameters(new).inertia)
        assert new[0] > 0.0 and lam[0] + lam[1] > lam[2] and lam[0] > 0.0
        # ranges (module docstring of sysid.acquisition.truth); 1e-12 absorbs float rounding
        assert np.all(np.abs(new[:4] - nom[:4]) <= r * np.abs(nom[:4]) + 1e-12)
        allowance = (1.0 + r) * delta_axes * _inertia_spread(nom)
        assert np.all(np.abs(new[4:] - nom[4:]) <= r * np.abs(nom[4:]) + allowance + 1e-12)
    fr, fr_nom = phi[reg.n_inertial:], nominal[reg.n_inertial:]
    assert np.all(np.abs(fr - fr_nom) <= pert.friction * fr_nom + 1e-12) and np.all(fr >= 0.0)


@settings(max_examples=40, derandomize=True, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), which=st.sampled_from(["ever6", "vsa_torso"]))
def test_truth_is_consistent_and_within_ranges(ever6, vsa_torso, seed, which):
    _check_truth(ever6 if which == "ever6" else vsa_torso, seed, TruthPerturbation())


@settings(max_examples=15, derandomize=True, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), r=st.floats(0.0, 0.6), axis=st.floats(0.0, 30.0), f=st.floats(0.0, 0.9))
def test_truth_ranges_hold_for_other_settings(ever6, seed, r, axis, f):
    _check_truth(ever6, seed, TruthPerturbation(r, axis, f))


def test_truth_differs_from_nominal_by_a_fair_amount(ever6):
    truth = draw_true_robot(ever6)
    nominal = Regressor(ever6).nominal()
    masses = truth.parameters[0:60:10] / nominal[0:60:10] - 1.0
    # the default ±20 % range is used: some mass moves by more than 5 %
    assert np.abs(masses).max() > 0.05 and np.abs(masses).max() <= 0.2


def test_same_seed_same_truth_other_seed_other_truth(ever6):
    a = draw_true_robot(ever6, 7)
    b = draw_true_robot(ever6, 7)
    c = draw_true_robot(ever6, 8)
    assert np.array_equal(a.parameters, b.parameters)
    assert not np.allclose(a.parameters, c.parameters)
    assert draw_true_robot(ever6).seed == DEFAULT_TRUTH_SEED


def test_zero_perturbation_is_the_nominal_robot(ever6):
    truth = draw_true_robot(ever6, 3, TruthPerturbation(0.0, 0.0, 0.0))
    # FromDynamicParameters/toDynamicParameters round trip: 1e-15 relative
    np.testing.assert_allclose(truth.parameters, Regressor(ever6).nominal(), rtol=1e-12, atol=1e-15)


def test_true_model_dynamics_equal_the_regressor_with_true_parameters(vsa_torso):
    """The pinocchio model the simulator integrates is the one the truth vector describes."""
    truth = draw_true_robot(vsa_torso, 11)
    reg = Regressor(vsa_torso)
    q, dq, ddq = random_states(reg, 20, seed=1)
    data = truth.model.createData()
    tau_model = np.array([pin.rnea(truth.model, data, q[k], dq[k], ddq[k]) for k in range(len(q))])
    friction = truth.viscous * dq + truth.coulomb * coulomb_shape(dq)
    # same physics through two code paths (RNEA vs the torque regressor); 1e-10 N·m is rounding
    np.testing.assert_allclose(reg.torque(q, dq, ddq, truth.parameters), tau_model + friction, atol=1e-10)


def test_metadata_lists_the_regressor_names(ever6):
    meta = draw_true_robot(ever6).metadata()
    assert meta["parameters"]["names"] == list(Regressor(ever6).names)
    assert len(meta["parameters"]["values"]) == len(meta["parameters"]["nominal"]) == Regressor(ever6).n_params


def test_bad_inputs(ever6):
    with pytest.raises(InputError):
        TruthPerturbation(inertial=1.0)
    with pytest.raises(InputError):
        TruthPerturbation(axis_deg=45.0)
    with pytest.raises(InputError):
        draw_true_robot(ever6, -1)
    phi = Regressor(ever6).nominal()
    phi[0] = -1.0  # negative mass
    with pytest.raises(ModelError):
        TrueRobot(ever6, phi, Regressor(ever6).names, np.zeros(6), np.zeros(6))
