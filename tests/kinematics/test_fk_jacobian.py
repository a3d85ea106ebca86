"""Forward kinematics (eq. 2.2–2.4, 2.13) and the geometric Jacobian (eq. 2.10) of the torso's arms."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from sysid.errors import InputError, SysidError
from sysid.kinematics import (
    ARMS,
    arm_chain,
    end_effector_position,
    forward_kinematics,
    geometric_jacobian,
    position_jacobian,
    smallest_singular_value,
)
from sysid.model import load_robot

P_213 = np.array([[0, 1, 0], [0, 0, 1], [1, 0, 0]], dtype=float)


@pytest.fixture(scope="module")
def torso():
    robot = load_robot("vsa_torso")
    return robot, robot.model, robot.model.createData()


def _model_q(model: pin.Model, chain, q_arm: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A full configuration: the arm at q_arm, every other joint random (it must not matter)."""
    q = rng.uniform(-1.0, 1.0, model.nq)
    for name, value in zip(chain.joints, q_arm):
        q[model.joints[model.getJointId(name)].idx_q] = value
    return q


@pytest.mark.parametrize("arm", ARMS)
def test_fk_agrees_with_pinocchio_frames(torso, arm):
    _, model, data = torso
    chain = arm_chain(arm)
    rng = np.random.default_rng(1 if arm == "right" else 2)
    frame = model.getFrameId(chain.ee_frame)
    for _ in range(50):
        q_arm = rng.uniform(chain.lower, chain.upper)
        pin.framesForwardKinematics(model, data, _model_q(model, chain, q_arm, rng))
        # both compose the same four DH transforms in double precision: only rounding differs
        # (~1e-16 per operation), 1e-12 leaves a wide margin
        np.testing.assert_allclose(forward_kinematics(chain, q_arm), data.oMf[frame].homogeneous, atol=1e-12)
        np.testing.assert_allclose(end_effector_position(chain, q_arm), data.oMf[frame].translation, atol=1e-12)


def test_base_frames_are_eq_2_13_and_its_mirror():
    right, left = arm_chain("right"), arm_chain("left")
    np.testing.assert_array_equal(right.base[:3, :3], P_213)  # [x_g; y_g; z_g] = P [x_0; y_0; z_0]
    np.testing.assert_array_equal(right.base[:3, 3], 0.0)  # global origin = right frame 0
    # q = 0 is the tables' initial pose: arm horizontal, pointing backward (-x) at shoulder height
    np.testing.assert_allclose(end_effector_position(right, np.zeros(4)), [-0.26, 0.16, 0.0], atol=1e-15)
    rng = np.random.default_rng(3)
    for _ in range(20):  # mirror through y_g = 0.32: FK_left(-q1, -q2, -q3, q4) = mirror(FK_right(q))
        q = rng.uniform(-1.5, 1.5, 4)
        p_r = end_effector_position(right, q)
        p_l = end_effector_position(left, q * np.array([-1, -1, -1, 1]))
        np.testing.assert_allclose(p_l, [p_r[0], 0.64 - p_r[1], p_r[2]], atol=1e-14)  # rounding only


def test_batched_positions_and_bad_shapes():
    chain = arm_chain("right")
    q = np.random.default_rng(4).uniform(chain.lower, chain.upper, (7, 4))
    batch = end_effector_position(chain, q)
    assert batch.shape == (7, 3)
    np.testing.assert_array_equal(batch[3], end_effector_position(chain, q[3]))
    with pytest.raises(InputError, match=r"shape \(4,\)"):
        end_effector_position(chain, np.zeros(3))
    with pytest.raises(SysidError, match="no DH arm tables"):
        arm_chain("right", robot="ever6")
    with pytest.raises(SysidError, match="--arm right"):
        arm_chain("middle")


@pytest.mark.parametrize("arm", ARMS)
def test_jacobian_agrees_with_finite_differences(arm):
    chain = arm_chain(arm)
    rng = np.random.default_rng(5)
    h = 1e-6
    for _ in range(30):
        q = rng.uniform(chain.lower, chain.upper)
        jp = position_jacobian(chain, q)
        fd = np.column_stack([(end_effector_position(chain, q + h * e) - end_effector_position(chain, q - h * e))
                              / (2 * h) for e in np.eye(4)])
        # central differences: truncation ~h²·|p'''| ≈ 3e-13 m/rad, rounding ~eps·|p|/h ≈ 1e-10 m/rad
        np.testing.assert_allclose(jp, fd, atol=1e-8)


@pytest.mark.parametrize("arm", ARMS)
def test_jacobian_agrees_with_pinocchio(torso, arm):
    _, model, data = torso
    chain = arm_chain(arm)
    rng = np.random.default_rng(6)
    frame = model.getFrameId(chain.ee_frame)
    cols = [model.joints[model.getJointId(j)].idx_v for j in chain.joints]
    for _ in range(20):
        q_arm = rng.uniform(chain.lower, chain.upper)
        q = _model_q(model, chain, q_arm, rng)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        ref = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)[:, cols]
        # eq. 2.10 and pinocchio's spatial algebra give the same numbers up to rounding
        np.testing.assert_allclose(geometric_jacobian(chain, q_arm), ref, atol=1e-12)


def test_stretched_arm_is_singular():
    chain = arm_chain("right")
    # q4 = 0: forearm in line with the upper arm, no radial velocity -> J_P loses rank
    assert smallest_singular_value(position_jacobian(chain, np.array([-1.0, 0.3, 0.2, 0.0]))) < 1e-12
    assert smallest_singular_value(position_jacobian(chain, np.array([-1.0, 0.3, 0.2, -1.2]))) > 0.01
