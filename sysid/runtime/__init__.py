"""Runtime: controllers that run at the control period on a robot or the simulated plant.

:mod:`~sysid.runtime.pid` (joint PID with saturation and anti-windup, seed 001 §3.2),
:mod:`~sysid.runtime.gravity` (gravity compensation from identified or nominal parameters),
:mod:`~sysid.runtime.reach` (seed 001's reaching task on the simulated robot).
"""

from __future__ import annotations

from sysid.runtime.gravity import GRAVITY_SOURCES, GravityCompensation
from sysid.runtime.pid import (
    CONTROL_PERIOD_S,
    DEFAULT_BANDWIDTH_HZ,
    DEFAULT_INTEGRAL_TIME_S,
    JointPID,
    PIDGains,
    PIDTerms,
)
from sysid.runtime.reach import REST_POSE_DEG, ReachResult, ReachSpec, reach, run_reach, settling_time

__all__ = [
    "CONTROL_PERIOD_S", "DEFAULT_BANDWIDTH_HZ", "DEFAULT_INTEGRAL_TIME_S", "GRAVITY_SOURCES", "GravityCompensation",
    "JointPID", "PIDGains", "PIDTerms", "REST_POSE_DEG", "ReachResult", "ReachSpec", "reach", "run_reach",
    "settling_time",
]
