"""Range switching (paper §V-B, Fig. 9): the operator moves joint 4 up and down past θ_u = 100°
and θ_l = 30°; with α (eq. 20) the damping rises near the bounds and the arm stops close to them.

Metrics: ``overshoot_upper_deg`` / ``overshoot_lower_deg`` (how far past the bounds the arm
went), the joint's range and the peak α. Goal (with α): the worst overshoot is at most
:data:`OVERSHOOT_GOAL_DEG`; without α the run is the comparison of Fig. 9a and has no goal.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np

from sysid.scenarios.spec import Goal, Scenario, ScenarioOption, ScenarioResult, ScenarioSpec

__all__ = ["OVERSHOOT_GOAL_DEG", "SCENARIO"]

#: The goal with α: at most this far past θ_u or θ_l [deg]. Fig. 9b shows the arm stopping within
#: a few degrees of the bounds while the operator's hand goes 10° past them.
OVERSHOOT_GOAL_DEG = 5.0
_PERIOD_S = 6.0  # one up-and-down of the operator's hand


def run(spec: ScenarioSpec) -> ScenarioResult:
    """Simulate the operator moving joint 4 from 20° to 110° and back, ``spec.alpha`` deciding eq. 20."""
    from sysid.runtime.human import HandCoupling
    from sysid.runtime.presets import preset
    from sysid.scenarios.harness import run_admitted, setup
    from sysid.scenarios.robot_joints import scenario_joints

    run_ = setup(spec)
    robot = run_.robot
    joints_of = scenario_joints(spec.robot, "alpha")
    (name, paper), = joints_of.admitted
    joint = preset("alpha", use_alpha=spec.alpha)[paper]
    joints = [replace(joint, name=name)]
    duration = spec.duration or SCENARIO.default_duration_s
    j = robot.joints.index(name)

    def intent(t: float) -> tuple[np.ndarray, np.ndarray]:  # the operator's hand: 20°..110° and back
        w = 2 * math.pi / _PERIOD_S
        return (np.radians([65.0 + 45.0 * math.sin(w * t)]), np.radians([45.0 * w * math.cos(w * t)]))

    person = HandCoupling((j,), np.array([8.0]), np.array([0.5]), intent, robot.dof)
    _, log, warnings = run_admitted(run_, joints, [name], joints_of.hold_deg, person, duration)
    q4 = np.degrees(log.q[:, j])
    metrics = {
        "overshoot_upper_deg": float(max(0.0, q4.max() - joint.upper_deg)),
        "overshoot_lower_deg": float(max(0.0, joint.lower_deg - q4.min())),
        "joint4_range_deg": [float(q4.min()), float(q4.max())],
        "theta_u_deg": joint.upper_deg, "theta_l_deg": joint.lower_deg, "alpha": spec.alpha,
        "peak_alpha": float(np.max(log.alpha)),
    }
    return ScenarioResult(spec, metrics, log, robot.joints, warnings, robot)


def goal(spec: ScenarioSpec, metrics: dict) -> Goal | None:
    """With α: the worst overshoot past a bound at most :data:`OVERSHOOT_GOAL_DEG`; without: none."""
    if not spec.alpha:
        return None
    worst = max(metrics["overshoot_upper_deg"], metrics["overshoot_lower_deg"])
    return Goal("worst overshoot past θ_u, θ_l [deg]", worst, OVERSHOOT_GOAL_DEG, "<=",
                "Fig. 9b: with α the arm stops near the bounds")


def key(spec: dict[str, Any]) -> str:
    """``alpha_on`` / ``alpha_off``."""
    return "alpha_on" if spec.get("alpha", True) else "alpha_off"


def section(ctx: Any, runs: dict[str, Any]) -> Any:
    """Fig. 9: the two runs side by side, with their overshoot table."""
    from sysid.scenarios.fig_interaction import plot_alpha
    from sysid.render.html import ReportFigure, Section, metric_table

    if "alpha_on" not in runs or "alpha_off" not in runs:
        return Section("alpha", SCENARIO.title, (ctx.note("alpha runs with and without α missing"),))
    pair = {"without α": runs["alpha_off"], "with α": runs["alpha_on"]}
    return Section("alpha", SCENARIO.title, (
        metric_table(pair, [("overshoot above θᵤ [deg]", "overshoot_upper_deg"),
                            ("overshoot below θₗ [deg]", "overshoot_lower_deg"),
                            ("joint-4 range [deg]", "joint4_range_deg"), ("peak α", "peak_alpha")]),
        ReportFigure("fig-alpha", "Variable damping to reflect the workspace (paper Fig. 9)",
                     "The operator moves joint 4 up and down past θᵤ and θₗ. Without α (a) the admittance "
                     "follows the push past the bounds; with α (eq. 20) (b) the damping rises near them and "
                     "the motion stops close to the bounds.", plot_alpha(runs["alpha_off"], runs["alpha_on"])),
    ))


SCENARIO = Scenario(
    name="alpha", title="Range switching (α)",
    summary="range switching (Fig. 9): the operator moves joint 4 past θ_u and θ_l, with or without α (eq. 20)",
    run=run, goal=goal, key=key, section=section, figure_ids=("fig-alpha",),
    options=(ScenarioOption("alpha", "bool", True, "alpha: apply eq. 20."),),
    default_duration_s=18.0, quick_duration_s=6.0,
    demo_runs=({"alpha": True}, {"alpha": False}),
)
