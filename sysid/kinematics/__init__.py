"""Kinematics of DH arms (seed 001): forward kinematics, Jacobian, differential IK, minimum jerk.

:mod:`~sysid.kinematics.chain` (an arm's DH chain in the global base frame, eq. 2.2–2.4,
2.13), :mod:`~sysid.kinematics.jacobian` (eq. 2.10), :mod:`~sysid.kinematics.ik` (eq. 2.12
with damped least squares and joint limits), :mod:`~sysid.kinematics.minjerk` (the report's
``minjerkstep``) and :mod:`~sysid.kinematics.plan` (reach plans at the control period).
"""

from __future__ import annotations

from sysid.kinematics.chain import (
    ARMS,
    ArmChain,
    arm_chain,
    end_effector_position,
    forward_kinematics,
    frame_origins_axes,
)
from sysid.errors import UnreachableTargetError
from sysid.kinematics.ik import IKResult, IKSettings, differential_ik_step, dls_step, solve_ik
from sysid.kinematics.jacobian import geometric_jacobian, position_jacobian, smallest_singular_value
from sysid.kinematics.minjerk import MINJERK_PEAK_VELOCITY_FACTOR, minjerk_profile, minjerk_step
from sysid.kinematics.plan import PLAN_METHODS, ReachPlan, plan_reach

__all__ = [
    "ARMS", "ArmChain", "IKResult", "IKSettings", "MINJERK_PEAK_VELOCITY_FACTOR", "PLAN_METHODS", "ReachPlan",
    "UnreachableTargetError", "arm_chain", "differential_ik_step", "dls_step", "end_effector_position",
    "forward_kinematics", "frame_origins_axes", "geometric_jacobian", "minjerk_profile", "minjerk_step",
    "plan_reach", "position_jacobian", "smallest_singular_value", "solve_ik",
]
