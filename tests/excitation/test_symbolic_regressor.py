"""The CasADi-symbolic regressor equals pinocchio's (sysid.regressor.symbolic)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from sysid.errors import InputError
from sysid.model import load_robot, robot_from_urdf
from sysid.regressor import FrictionModel, Regressor
from sysid.regressor.symbolic import SymbolicRegressor

from tests.helpers import random_chain_urdf

# The bar is 1e-10 N·m per unit parameter; both sides evaluate the same recursion in
# double precision, so the observed difference is round-off (~1e-14 for entries of size ~10).
ATOL = 1e-10


def _mixed_chain(seed: int) -> str:
    """A random chain whose even joints are prismatic (unaligned axes)."""
    text = random_chain_urdf(5, seed)
    for i in (2, 4):
        text = text.replace(f'<joint name="j{i}" type="revolute">', f'<joint name="j{i}" type="prismatic">')
    return text


ROBOTS = {
    "ever6": lambda: load_robot("ever6"),
    "ever6_all": lambda: load_robot("ever6", joints=[]),
    "ever6_locked": lambda: load_robot("ever6", joints=["r_joint1", "r_joint4"], locked={"r_joint2": 0.5}),
    "vsa_torso": lambda: load_robot("vsa_torso"),
    "random6": lambda: robot_from_urdf(random_chain_urdf(6, seed=11)),
    "prismatic_mix": lambda: robot_from_urdf(_mixed_chain(seed=4)),
}


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_inertial_block_matches_compute_joint_torque_regressor(name):
    robot = ROBOTS[name]()
    sym = SymbolicRegressor(robot)
    model = robot.model
    data = model.createData()
    rng = np.random.default_rng(3)
    q, dq, ddq = rng.uniform(-2.0, 2.0, (3, 25, robot.dof))
    got = sym.matrix(q, dq, ddq)[:, :, : sym.numeric.n_inertial]
    for k in range(q.shape[0]):
        expected = pin.computeJointTorqueRegressor(model, data, q[k], dq[k], ddq[k])
        np.testing.assert_allclose(got[k], expected, rtol=0, atol=ATOL)


def test_prismatic_joints_are_really_there():
    robot = robot_from_urdf(_mixed_chain(seed=4))
    kinds = [robot.model.joints[j].shortname() for j in range(1, robot.model.njoints)]
    assert "JointModelPrismaticUnaligned" in kinds and "JointModelRevoluteUnaligned" in kinds


@pytest.mark.parametrize("terms,eps", [(("fv", "fc"), 0.01), (("fv", "fc", "fo", "Ia"), 0.05)])
def test_friction_columns_and_torque_match_the_numeric_regressor(terms, eps):
    robot = load_robot("ever6")
    friction = FrictionModel.uniform(robot.joints, terms, coulomb_eps=eps)
    sym, num = SymbolicRegressor(robot, friction), Regressor(robot, friction)
    rng = np.random.default_rng(5)
    q, dq, ddq = rng.uniform(-1.5, 1.5, (3, 10, robot.dof))
    # full regressor including friction: same round-off bound as above
    np.testing.assert_allclose(sym.matrix(q, dq, ddq), num.matrix(q, dq, ddq), rtol=0, atol=ATOL)
    tau_fun = sym.torque_function()
    tau = np.array(tau_fun.map(q.shape[0])(q.T, dq.T, ddq.T)).T
    # torques of ~10 N·m from 72-term dot products: 1e-9 N·m leaves room for summation order
    np.testing.assert_allclose(tau, num.torque(q, dq, ddq, num.nominal()), rtol=0, atol=1e-9)


def test_base_column_selection_and_shape_errors():
    robot = load_robot("ever6", joints=["r_joint1", "r_joint2"])
    sym = SymbolicRegressor(robot)
    fun = sym.function(columns=np.array([0, 5, 20]))
    assert fun.size_out(0) == (2, 3)
    with pytest.raises(InputError, match="shape"):
        sym.matrix(np.zeros((2, 3)), np.zeros((2, 3)), np.zeros((2, 3)))
    with pytest.raises(InputError, match="phi must have shape"):
        sym.torque_function(np.zeros(3))
