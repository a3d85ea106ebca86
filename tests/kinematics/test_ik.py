"""Differential IK (eq. 2.12) with damped least squares and joint limits; reachability errors."""

from __future__ import annotations

import numpy as np
import pytest

from sysid.errors import InputError, SysidError
from sysid.kinematics import (
    ARMS,
    IKSettings,
    UnreachableTargetError,
    arm_chain,
    differential_ik_step,
    dls_step,
    end_effector_position,
    position_jacobian,
    solve_ik,
)
from sysid.pipeline.reach_run import REST_POSE_DEG


@pytest.mark.parametrize("arm", ARMS)
def test_reachable_targets_within_1_mm(arm):
    chain = arm_chain(arm)
    rng = np.random.default_rng(10 if arm == "right" else 11)
    q_rest = np.radians(REST_POSE_DEG[arm])
    worst = 0.0
    for _ in range(40):
        target = end_effector_position(chain, rng.uniform(chain.lower, chain.upper))  # reachable by construction
        result = solve_ik(chain, target, q_rest)
        achieved = float(np.linalg.norm(end_effector_position(chain, result.q) - target))
        worst = max(worst, achieved)
        assert result.converged and achieved <= 1e-3  # the 1 mm
        assert np.all(result.q >= chain.lower) and np.all(result.q <= chain.upper)
    # the solver's own tolerance is 1e-6 m; the 1 mm requirement holds with three decades to spare
    assert worst <= IKSettings().tolerance_m
    print(f"\n{arm}: worst IK error over 40 reachable targets {worst:.2e} m")


def test_solution_stays_near_the_start_when_it_can():
    chain = arm_chain("right")
    q0 = np.radians(REST_POSE_DEG["right"])
    target = end_effector_position(chain, q0 + np.radians([-5.0, 3.0, 2.0, -4.0]))
    result = solve_ik(chain, target, q0)
    assert np.abs(result.q - q0).max() < np.radians(10.0)  # the near branch, not a far redundant one


@pytest.mark.parametrize("target, fragment", [
    ((0.5, 0.0, 0.0), "the arm reaches 0.080..0.260 m"),        # beyond the stretched arm
    ((0.02, 0.16, 0.02), "the arm reaches 0.080..0.260 m"),     # inside the folded arm
    ((0.0, 0.16, 0.2), "within its joint limits"),              # in the shell, but behind the limits
])
def test_out_of_reach_is_one_clear_line(target, fragment):
    chain = arm_chain("right")
    with pytest.raises(UnreachableTargetError) as info:
        solve_ik(chain, target, np.radians(REST_POSE_DEG["right"]))
    message = str(info.value)
    assert isinstance(info.value, SysidError) and isinstance(info.value, ValueError)
    assert "\n" not in message and "out of reach of the right arm" in message and fragment in message


def test_bad_target_is_an_input_error():
    with pytest.raises(InputError, match="3 finite coordinates"):
        solve_ik(arm_chain("left"), (0.1, np.nan, 0.0))


def test_damping_bounds_the_step_at_a_singularity():
    chain = arm_chain("right")
    q = np.array([-1.0, 0.3, 0.2, 0.0])  # stretched: radial motion impossible to first order
    shoulder_dir = chain.shoulder - end_effector_position(chain, q)
    dp = 1e-3 * shoulder_dir / np.linalg.norm(shoulder_dir)  # 1 mm towards the shoulder
    step = dls_step(chain, q, dp)
    # undamped, J⁺ is unbounded here; with λ_max = 0.01 m the step is at most |dp|/(2 λ) = 0.05 rad
    assert np.isfinite(step).all() and np.linalg.norm(step) <= 0.05 + 1e-12


def test_joint_limits_are_kept_and_the_other_joints_take_over():
    chain = arm_chain("right")
    q = np.radians(REST_POSE_DEG["right"]).copy()
    q[3] = chain.lower[3]  # elbow folded to its limit
    p = end_effector_position(chain, q)
    radial = (p - chain.shoulder) / np.linalg.norm(p - chain.shoulder)
    push = -position_jacobian(chain, q)[:, 3]  # where the elbow would take the tool past its limit
    dp = push - (push @ radial) * radial  # keep the part the shoulder joints can do (tangential)
    dp *= 2e-3 / np.linalg.norm(dp)
    step = dls_step(chain, q, dp)
    assert np.all(q + step >= chain.lower) and np.all(q + step <= chain.upper)
    assert step[3] >= 0.0  # the pinned elbow does not move past its limit
    achieved = end_effector_position(chain, q + step) - p
    # the three shoulder joints span the tangent plane: the 2 mm step is achieved to first
    # order, the rest is the second-order term (~0.26 m · (8e-3 rad)² ≈ 2e-5 m)
    np.testing.assert_allclose(achieved, dp, atol=5e-5)


def test_differential_step_is_eq_2_12_to_first_order():
    chain = arm_chain("left")
    q = np.radians([100.0, 10.0, -15.0, -60.0])
    p_dot, dt = np.array([0.05, -0.02, 0.08]), 0.008
    q_next = differential_ik_step(chain, q, p_dot, dt)
    moved = end_effector_position(chain, q_next) - end_effector_position(chain, q)
    np.testing.assert_allclose(position_jacobian(chain, q) @ (q_next - q), p_dot * dt, atol=1e-15)  # J_P Δθ = ṗ dt
    # the position moves by J_P Δθ plus a second-order term bounded by ½ · 0.26 m · (Σ|Δθ_i|)²
    # (every second derivative of p is at most the arm's length 0.26 m)
    assert np.linalg.norm(moved - p_dot * dt) <= 0.5 * 0.26 * np.abs(q_next - q).sum() ** 2
    with pytest.raises(InputError, match="dt > 0"):
        differential_ik_step(chain, q, p_dot, 0.0)
