"""URDF loading and RobotSpec joint selection (sysid.model.urdf, sysid.model.robot)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from sysid.errors import InputError, JointMismatchError, ModelError, UnknownRobotError
from sysid.model import load_robot, parse_joint_list, parse_locks, robot_from_urdf

from tests.helpers import random_chain_urdf


def test_missing_urdf(tmp_path):
    with pytest.raises(InputError, match="not found"):
        load_robot(str(tmp_path / "robot.urdf"))


def test_malformed_urdf_is_one_line(tmp_path):
    path = tmp_path / "bad.urdf"
    path.write_text('<robot name="x"><link name="a"/><joint name="j" type="revolute">'
                    '<parent link="a"/><child link="b"/></joint></robot>')
    with pytest.raises(ModelError) as info:
        load_robot(str(path))
    message = str(info.value)
    assert "\n" not in message and str(path) in message and "limits" in message


def test_not_xml(tmp_path):
    path = tmp_path / "x.urdf"
    path.write_text("hello")
    with pytest.raises(ModelError, match="not a URDF"):
        load_robot(str(path))


def test_continuous_joint_is_refused_with_the_fix():
    with pytest.raises(ModelError, match="continuous"):
        robot_from_urdf(random_chain_urdf(3, seed=2, continuous=True))


def test_unknown_bundled_name():
    with pytest.raises(UnknownRobotError, match="bundled robots are"):
        load_robot("ever7")


def test_subset_and_locks_build_a_reduced_model(ever6):
    robot = load_robot("ever6", joints=["r_joint1", "r_joint4"], locked={"r_joint2": math.radians(30)})
    assert robot.joints == ("r_joint1", "r_joint4") and robot.model.nq == 2
    assert robot.locked["r_joint2"] == pytest.approx(math.radians(30))
    # The reduced model's dynamics equal the full model's with the locked joints held still.
    q = np.array([0.3, 0.7])
    dq = np.array([0.5, -0.2])
    ddq = np.array([1.0, 2.0])
    full = robot.full_model
    qf = robot.q_full(q)
    vf = np.zeros(full.nv)
    af = np.zeros(full.nv)
    for k, name in enumerate(robot.joints):
        iv = full.joints[full.getJointId(name)].idx_v
        vf[iv], af[iv] = dq[k], ddq[k]
    full.armature[:] = 0.0
    tau_full = pin.rnea(full, full.createData(), qf, vf, af)
    reduced = robot.model.copy()
    reduced.armature[:] = 0.0
    tau_red = pin.rnea(reduced, reduced.createData(), q, dq, ddq)
    idx = [full.joints[full.getJointId(n)].idx_v for n in robot.joints]
    np.testing.assert_allclose(tau_red, tau_full[idx], atol=1e-12)  # same physics, round-off only


def test_joint_selection_errors(ever6):
    with pytest.raises(JointMismatchError, match="r_joint9"):
        ever6.select(["r_joint9"])
    with pytest.raises(JointMismatchError, match="twice"):
        ever6.select(["r_joint1", "r_joint1"])
    with pytest.raises(JointMismatchError, match="cannot lock"):
        ever6.select(locked={"r_joint1": 0.0})
    with pytest.raises(InputError, match="outside its range"):
        load_robot("ever6", joints=["r_joint1"], locked={"r_joint2": math.radians(150)})


def test_cli_parsers():
    assert parse_joint_list(None) is None and parse_joint_list("all") == []
    assert parse_joint_list("a, b") == ["a", "b"]
    assert parse_locks(["j3=-50"]) == {"j3": pytest.approx(math.radians(-50))}
    with pytest.raises(InputError, match="NAME=DEGREES"):
        parse_locks(["j3"])


def test_armature_is_in_the_reduced_model(ever6):
    for name, motor in zip(ever6.joints, ever6.motors):
        iv = ever6.model.joints[ever6.model.getJointId(name)].idx_v
        assert ever6.model.armature[iv] == pytest.approx(motor.gear_ratio**2 * motor.rotor_inertia)
