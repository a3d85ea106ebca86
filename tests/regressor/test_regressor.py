"""Y·phi reproduces pinocchio's RNEA plus the friction model (sysid.regressor.regressor)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sysid.errors import InputError
from sysid.model import BUNDLED, load_robot, robot_from_urdf
from sysid.regressor import FrictionModel, Regressor, coulomb_shape

from tests.helpers import random_chain_urdf

# 1e-9 N·m is the bar; actual agreement is ~1e-14 (round-off of two evaluations of
# the same recursion), so the check is sharp.
ATOL = 1e-9


def _reference(robot, q, dq, ddq, fv, fc, fo, eps):
    model = robot.model
    data = model.createData()
    rnea = np.array([pin.rnea(model, data, q[k], dq[k], ddq[k]) for k in range(len(q))])
    return rnea + fv * dq + fc * coulomb_shape(dq, eps) + fo


def _robots():
    robots = {name: entry.load() for name, entry in BUNDLED.items()}
    robots["ever6_all"] = load_robot("ever6", joints=[])
    robots["random6"] = robot_from_urdf(random_chain_urdf(6, seed=7))
    return robots


ROBOTS = _robots()


@pytest.mark.parametrize("name", sorted(ROBOTS))
@settings(max_examples=15, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**31 - 1))
def test_regressor_matches_rnea_plus_friction(name, seed):
    robot = ROBOTS[name]
    reg = Regressor(robot)
    rng = np.random.default_rng(seed)
    n = robot.dof
    q, dq, ddq = rng.uniform(-2, 2, (3, 5, n))
    phi = reg.nominal()
    fv = np.array([f.viscous for f in robot.friction])
    fc = np.array([f.coulomb for f in robot.friction])
    expected = _reference(robot, q, dq, ddq, fv, fc, 0.0, reg.friction.coulomb_eps)
    np.testing.assert_allclose(reg.torque(q, dq, ddq, phi), expected, rtol=0, atol=ATOL)


@settings(max_examples=20, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**31 - 1))
def test_random_parameters_offset_and_armature_columns(seed):
    """With every term identified and random (physically consistent) links, Y·phi = RNEA + friction."""
    rng = np.random.default_rng(seed)
    robot = robot_from_urdf(random_chain_urdf(int(rng.integers(2, 7)), seed=seed))
    n = robot.dof
    armature = rng.uniform(0, 0.2, n)
    robot.model.armature[:] = armature
    reg = Regressor(robot, FrictionModel.uniform(robot.joints, ("fv", "fc", "fo", "Ia"), coulomb_eps=0.0))
    fv, fc, fo = rng.uniform(0, 1, (3, n))
    fo -= 0.5
    inertial = reg.nominal()[: reg.n_inertial]
    friction = np.column_stack([fv, fc, fo, armature]).ravel()
    phi = np.concatenate([inertial, friction])
    q, dq, ddq = rng.uniform(-2, 2, (3, 4, n))
    expected = _reference(robot, q, dq, ddq, fv, fc, fo, 0.0)  # eps = 0: the paper's sign()
    np.testing.assert_allclose(reg.torque(q, dq, ddq, phi), expected, rtol=0, atol=ATOL)
    np.testing.assert_array_equal(reg.known_torque(ddq), 0.0)  # armature identified: nothing known


def test_names_follow_the_design(ever6):
    reg = Regressor(ever6)
    assert reg.names[:10] == tuple(f"l_link1.{p}" for p in ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy",
                                                               "Ixz", "Iyz", "Izz"))
    assert reg.names[-2:] == ("r_joint4.fv", "r_joint4.fc")
    assert reg.n_params == 10 * 6 + 2 * 6


def test_per_joint_friction_model(ever6):
    fm = FrictionModel.per_joint(ever6.joints, {"r_joint1": ["viscous"], "l_joint4": ["viscous", "coulomb",
                                                                                     "armature"]})
    reg = Regressor(ever6, fm)
    assert "r_joint1.fc" not in reg.names and "l_joint4.Ia" in reg.names
    with pytest.raises(InputError, match="unknown joint"):
        FrictionModel.per_joint(ever6.joints, {"x": ["viscous"]})
    with pytest.raises(InputError, match="unknown term"):
        FrictionModel.uniform(ever6.joints, ["stiction"])


def test_shape_errors(ever6):
    reg = Regressor(ever6)
    with pytest.raises(InputError, match=r"shape \(N, 6\)"):
        reg.matrix(np.zeros((4, 5)), np.zeros((4, 5)), np.zeros((4, 5)))
    with pytest.raises(InputError, match="phi must have shape"):
        reg.torque(np.zeros(6), np.zeros(6), np.zeros(6), np.zeros(3))


def test_prepare_computes_what_a_forked_worker_would_otherwise_compute():
    """After ``prepare()`` the layout, the friction entries and the gather index are the object's own
    (a fork inherits them), and its entries are those of a fresh regressor."""
    from sysid.model import load_robot

    robot = load_robot("ever6", joints=[])
    reg = Regressor(robot)
    assert reg.prepare() is reg
    assert {"layout", "friction_entries", "_gather_index"} <= set(vars(reg))
    fresh = Regressor(robot)
    q = np.zeros((3, robot.dof)) + 0.1
    np.testing.assert_array_equal(reg.compact(q, q, q), fresh.compact(q, q, q))


def test_nominal_is_computed_once_and_handed_out_as_a_copy(ever6):
    """Cross-validation asks for the nominal parameters per fold: computed once, and a caller
    writing into its copy changes no later answer."""
    reg = Regressor(ever6)
    first = reg.nominal()
    first[:] = -1.0
    again = reg.nominal()
    assert np.all(again != -1.0) and again is not reg.nominal()
    model = ever6.model
    inertial = np.concatenate([model.inertias[j].toDynamicParameters() for j in range(1, model.njoints)])
    np.testing.assert_array_equal(again[:len(inertial)], inertial)
