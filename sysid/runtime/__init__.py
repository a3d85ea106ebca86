"""Runtime: controllers that run at the control period on a robot or the simulated plant.

:mod:`~sysid.runtime.observer` (generalised-momentum observer, eq. 11-16),
:mod:`~sysid.runtime.admittance` (variable admittance, eq. 17-24) and its paper presets
(:mod:`~sysid.runtime.presets`), :mod:`~sysid.runtime.dynamics` (the identified model they
run on), :mod:`~sysid.runtime.human` (person models), :mod:`~sysid.runtime.loop` (the 10 ms
interaction tick),
:mod:`~sysid.runtime.pid` (joint PID with saturation and anti-windup, seed 001 §3.2),
:mod:`~sysid.runtime.gravity` (gravity compensation from identified or nominal parameters).
Seed 001's reaching task on the simulated robot is :mod:`sysid.pipeline.reach_run`.
"""

from __future__ import annotations

from sysid.runtime.admittance import AdmittanceJoint, VariableAdmittance, damping_ratio_check, switching_coefficient
from sysid.runtime.dynamics import RigidBodyModel, identified_dynamics, nominal_dynamics
from sysid.runtime.gravity import GRAVITY_SOURCES, GravityCompensation
from sysid.runtime.human import BodyContact, HandCoupling
from sysid.runtime.loop import InteractionLog, run_interaction
from sysid.runtime.observer import MomentumObserver, ObserverGains, replay_observer
from sysid.runtime.presets import PRESETS, preset
from sysid.runtime.pid import (
    CONTROL_PERIOD_S,
    DEFAULT_BANDWIDTH_HZ,
    DEFAULT_INTEGRAL_TIME_S,
    JointPID,
    PIDGains,
    PIDTerms,
)

__all__ = [
    "AdmittanceJoint", "BodyContact", "HandCoupling", "InteractionLog", "MomentumObserver", "ObserverGains",
    "PRESETS", "RigidBodyModel", "VariableAdmittance", "damping_ratio_check", "identified_dynamics",
    "nominal_dynamics", "preset", "replay_observer", "run_interaction", "switching_coefficient",
    "CONTROL_PERIOD_S", "DEFAULT_BANDWIDTH_HZ", "DEFAULT_INTEGRAL_TIME_S", "GRAVITY_SOURCES", "GravityCompensation",
    "JointPID", "PIDGains", "PIDTerms",
]
