"""Small synthetic inputs for the figure tests: scenario runs and torque comparisons, no simulation."""

from __future__ import annotations

import math

import numpy as np

from sysid.report import ScenarioRun, TorqueComparison

__all__ = ["JOINTS", "comparison", "run"]

JOINTS = ("l_joint1", "l_joint2", "l_joint4", "r_joint1", "r_joint2", "r_joint4")


def run(name: str, seconds: float = 4.0, **spec) -> ScenarioRun:
    """A run shaped like the scenario ``name``'s (admitted joints, metrics), with smooth made-up signals."""
    t = np.arange(0.0, seconds, 0.01)
    k = t.size
    admitted = {"alpha": ("r_joint4",), "handshake": ("r_joint1", "r_joint4"),
                "hug": ("l_joint2", "l_joint4", "r_joint2", "r_joint4")}[name]
    q = np.tile(np.radians([45.0, 30.0, 30.0, 45.0, 30.0, 30.0]), (k, 1))
    dq = np.zeros_like(q)
    for i, j in enumerate(JOINTS):
        if j in admitted:
            q[:, i] += 0.3 * np.sin(2 * math.pi * 0.5 * t + i)
            dq[:, i] = 0.3 * math.pi * np.cos(2 * math.pi * 0.5 * t + i)
    tau = 0.5 * np.sin(2 * math.pi * t)[:, None] * np.ones(len(JOINTS))
    m = len(admitted)
    metrics = {"alpha": {"theta_u_deg": 100.0, "theta_l_deg": 30.0, "overshoot_upper_deg": 1.0,
                         "overshoot_lower_deg": 0.5},
               "handshake": {"pose_change_s": seconds / 2, "mean_abs_tau_ext_after_pose_change": 0.2},
               "hug": {"final_modification_deg": {j: 5.0 for j in admitted},
                       "planned_final_deg": {j: 40.0 for j in admitted}}}[name]
    full = {"name": name, "robot": "ever6", "alpha": True, "reference": "variable", "target_width": 0.5, **spec}
    from sysid.report import scenario_key

    return ScenarioRun(scenario_key(full), full, metrics, JOINTS, admitted, t, q, dq, q + 0.01, tau, 1.1 * tau,
                       q[:, [JOINTS.index(j) for j in admitted]] - 0.05, np.linspace(1.0, 20.0, k)[:, None] *
                       np.ones(m), np.full((k, m), 2.0))


def comparison(role: str, seed: int) -> TorqueComparison:
    """Measured = model + 0.05 N·m white noise, 500 samples of 6 joints."""
    rng = np.random.default_rng(seed)
    t = np.arange(500) * 0.01
    est = np.sin(t)[:, None] * np.arange(1, 7)
    return TorqueComparison(f"{role}.mcap", role, JOINTS, t, est + 0.05 * rng.standard_normal(est.shape), est,
                            np.full(6, 0.05))
