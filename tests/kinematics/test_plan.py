"""Reach plans: the report's cartesian pace generator and the joint-space plan from IK."""

from __future__ import annotations

import numpy as np
import pytest

from sysid.errors import InputError, UnreachableTargetError
from sysid.kinematics import arm_chain, end_effector_position, plan_reach
from sysid.pipeline.reach_run import REST_POSE_DEG

TARGETS = {"right": (0.2, 0.1, -0.05), "left": (0.2, 0.54, -0.05)}  # mirror images through y = 0.32 m


@pytest.mark.parametrize("arm", ["right", "left"])
def test_cartesian_plan_follows_the_straight_minimum_jerk_line(arm):
    chain = arm_chain(arm)
    q0 = np.radians(REST_POSE_DEG[arm])
    plan = plan_reach(chain, q0, TARGETS[arm], tmove=2.0, hold_s=1.0, dt=0.008)
    assert plan.n_ticks == 376 and plan.t[-1] == pytest.approx(3.0)
    np.testing.assert_array_equal(plan.q[0], q0)
    p0, target = end_effector_position(chain, q0), np.array(TARGETS[arm])
    # p_ref lies on the segment p0 -> target (minimum jerk per axis with one time law)
    s = (plan.p_ref - p0) @ (target - p0) / np.sum((target - p0) ** 2)
    np.testing.assert_allclose(plan.p_ref, p0 + s[:, None] * (target - p0), atol=1e-12)
    assert np.all(np.diff(s) >= -1e-12) and s[-1] == pytest.approx(1.0)
    # the joints follow it: each Euler step of eq. 2.12 errs by its second-order term, at most
    # ½ · 0.26 m · (Σ|Δθ|)² ≈ 1e-4 m at the peak joint speed (~1.5 rad/s · 8 ms per joint), and
    # the closed-loop term removes it over the next steps; the plan ends on the target
    tracked = np.linalg.norm(end_effector_position(chain, plan.q) - plan.p_ref, axis=1)
    assert tracked.max() < 1e-4 and tracked[-1] < 1e-6
    assert np.all(plan.q >= chain.lower - 1e-12) and np.all(plan.q <= chain.upper + 1e-12)
    assert np.abs(plan.dq[0]).max() < 0.05 and np.abs(plan.dq[-1]).max() < 1e-6  # starts and ends (nearly) at rest


def test_joint_plan_is_minimum_jerk_per_joint_to_the_ik_solution():
    chain = arm_chain("right")
    q0 = np.radians(REST_POSE_DEG["right"])
    plan = plan_reach(chain, q0, TARGETS["right"], tmove=2.0, hold_s=0.5, method="joint")
    np.testing.assert_allclose(end_effector_position(chain, plan.q[-1]), TARGETS["right"], atol=1e-6)
    np.testing.assert_allclose(plan.q[-1], plan.q_goal, atol=0.0)
    for k in (0, 250, -1):  # rest at the start, at the end of the move, and while holding
        assert np.abs(plan.dq[k]).max() < 1e-12 and np.abs(plan.ddq[k]).max() < 1e-12
    peak = np.abs(plan.dq).max(axis=0)
    np.testing.assert_allclose(peak, 1.875 * np.abs(plan.q_goal - q0) / 2.0, rtol=1e-9)  # τ = ½ on the grid


def test_plan_errors():
    chain = arm_chain("right")
    q0 = np.radians(REST_POSE_DEG["right"])
    with pytest.raises(UnreachableTargetError, match="out of reach"):
        plan_reach(chain, q0, (0.6, 0.1, 0.0))
    with pytest.raises(InputError, match="--plan cartesian or joint"):
        plan_reach(chain, q0, TARGETS["right"], method="spline")
    with pytest.raises(InputError, match="tmove >= 2 dt"):
        plan_reach(chain, q0, TARGETS["right"], tmove=0.01)
    with pytest.raises(InputError, match="outside the right arm's joint limits"):
        plan_reach(chain, np.radians([50.0, 0, 0, 0]), TARGETS["right"])
