"""The handshake (paper Fig. 11-16): a repetitive handshake at joints 1 and 4, then the person
lowers the hand at 8 s.

With the variable reference θ_d (eq. 22) the reference follows the new pose and the external
torque after the change, ``mean_abs_tau_ext_after_pose_change``, is smaller (Fig. 14) than with
the fixed one (Fig. 15, γ = 0); the phase-plot extents before and after are Fig. 12 and 16.
Goal (variable reference): θ_d of the last admitted joint (joint 4) has followed at least half
of the hand's lowering; the fixed reference is the comparison run and has no goal.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np

from sysid.scenarios.spec import Goal, Scenario, ScenarioOption, ScenarioResult, ScenarioSpec

__all__ = ["FOLLOW_GOAL", "HAND_K", "SCENARIO", "SHAKE_A", "SHAKE_F"]

#: The handshake partner: a relaxed arm (joint-space stiffness 3 N·m/rad, damping 0.5 N·m·s/rad,
#: softer than the robot's active stiffness K_a), shaking at 1 Hz by 4° at joint 1 and 8° at joint 4.
HAND_K = (3.0, 3.0)
SHAKE_F = 1.0
SHAKE_A = (4.0, 8.0)
#: Centre of the shake before and after the person lowers the hand [deg] (the paper: 7.83° and 40.69°).
CENTRE_BEFORE_DEG = (0.0, 60.0)
CENTRE_AFTER_DEG = (8.0, 40.0)
T_CHANGE_S, RAMP_S = 8.0, 1.0
#: The goal with the variable reference: θ_d of joint 4 ends at least this share of the way from the
#: old to the new centre (Fig. 14: the paper's reference ends on the new pose, share 1).
FOLLOW_GOAL = 0.5


def run(spec: ScenarioSpec) -> ScenarioResult:
    """Simulate the handshake and the pose change; ``spec.reference`` chooses θ_d (eq. 22) or a fixed one."""
    from sysid.runtime.human import HandCoupling
    from sysid.runtime.presets import preset
    from sysid.scenarios.harness import joint_index, run_admitted, setup
    from sysid.scenarios.robot_joints import scenario_joints

    run_ = setup(spec)
    robot = run_.robot
    gamma = None if spec.reference == "variable" else 0.0
    table = preset("handshake")
    joints_of = scenario_joints(spec.robot, "handshake")
    joints = [replace(table[paper], name=name, **({} if gamma is None else {"gamma_deg": gamma}))
              for name, paper in joints_of.admitted]
    duration = spec.duration or SCENARIO.default_duration_s
    t_change, ramp = T_CHANGE_S, RAMP_S
    f_shake = SHAKE_F
    names = joints_of.names
    idx = joint_index(robot, names)
    centre0 = np.array(CENTRE_BEFORE_DEG)
    centre1 = np.array(CENTRE_AFTER_DEG)
    amplitude = np.array(SHAKE_A)

    def intent(t: float) -> tuple[np.ndarray, np.ndarray]:
        s = min(max((t - t_change) / ramp, 0.0), 1.0)
        blend = s * s * (3 - 2 * s)
        dblend = (6 * s - 6 * s * s) / ramp if 0 < s < 1 else 0.0
        w = 2 * math.pi * f_shake
        centre = centre0 + blend * (centre1 - centre0)
        theta = centre + amplitude * math.sin(w * t)
        dtheta = dblend * (centre1 - centre0) + amplitude * w * math.cos(w * t)
        return np.radians(theta), np.radians(dtheta)

    person = HandCoupling(idx, np.array(HAND_K), np.array([0.5, 0.5]), intent, robot.dof)
    _, log, warnings = run_admitted(run_, joints, names, joints_of.hold_deg, person, duration)
    after = log.t >= t_change + 2.0
    before = (log.t >= 2.0) & (log.t < t_change)
    est = np.abs(log.tau_ext_est[:, list(idx)])
    true = np.abs(log.tau_ext_true[:, list(idx)])
    metrics = {
        "reference": spec.reference,
        "mean_abs_tau_ext_after_pose_change": float(np.mean(est[after])),
        "mean_abs_tau_ext_after_pose_change_per_joint": dict(zip(names, map(float, est[after].mean(axis=0)))),
        "mean_abs_tau_ext_true_after_pose_change": float(np.mean(true[after])),
        "mean_abs_tau_ext_before_pose_change": float(np.mean(est[before])),
        "final_reference_deg": dict(zip(names, map(float, np.degrees(log.theta_d[-1])))),
        "phase_extents_before": {n: _extents(log.q[before, i], log.dq[before, i]) for n, i in zip(names, idx)},
        "phase_extents_after": {n: _extents(log.q[after, i], log.dq[after, i]) for n, i in zip(names, idx)},
        "pose_change_s": t_change,
    }
    return ScenarioResult(spec, metrics, log, robot.joints, warnings, robot)


def _extents(q: np.ndarray, dq: np.ndarray) -> dict[str, list[float]]:
    return {"theta_deg": [float(np.degrees(q.min())), float(np.degrees(q.max()))],
            "dtheta_deg_s": [float(np.degrees(dq.min())), float(np.degrees(dq.max()))]}


def goal(spec: ScenarioSpec, metrics: dict) -> Goal | None:
    """Variable reference: the share of the hand's lowering θ_d of joint 4 followed, at least :data:`FOLLOW_GOAL`."""
    if spec.reference != "variable":
        return None
    final = list(metrics["final_reference_deg"].values())[-1]
    share = (CENTRE_BEFORE_DEG[-1] - final) / (CENTRE_BEFORE_DEG[-1] - CENTRE_AFTER_DEG[-1])
    return Goal("share of the hand's lowering followed by θ_d of joint 4", share, FOLLOW_GOAL, ">=",
                "Fig. 14: the variable reference follows the new pose")


def key(spec: dict[str, Any]) -> str:
    """``handshake_variable`` / ``handshake_fixed``."""
    return f"handshake_{spec.get('reference', 'variable')}"


def section(ctx: Any, runs: dict[str, Any]) -> Any:
    """Fig. 11, 12, 14, 15 and 16 from the variable and the fixed run."""
    from sysid.scenarios.fig_interaction import plot_handshake, plot_handshake_phase, plot_phase_change
    from sysid.render.html import ReportFigure, Section, metric_table

    var, fix = runs.get("handshake_variable"), runs.get("handshake_fixed")
    if var is None or fix is None:
        return Section("handshake", SCENARIO.title, (ctx.note("handshake runs (variable and fixed) missing"),))
    change = float(var.metrics.get("pose_change_s", T_CHANGE_S))
    pair = {"variable reference": var, "fixed reference": fix}
    return Section("handshake", SCENARIO.title, (
        metric_table(pair, [("mean |τ̂ₑₓₜ| before the pose change [N·m]", "mean_abs_tau_ext_before_pose_change"),
                            ("mean |τ̂ₑₓₜ| after the pose change [N·m]", "mean_abs_tau_ext_after_pose_change"),
                            ("per joint after [N·m]", "mean_abs_tau_ext_after_pose_change_per_joint"),
                            ("mean |τₑₓₜ| true after [N·m]", "mean_abs_tau_ext_true_after_pose_change"),
                            ("final reference θ_d [deg]", "final_reference_deg")]),
        ReportFigure("fig-handshake", "Handshake (paper Fig. 11)",
                     "Before the pose change: (a) the person's torque estimated by the observer, (b) the "
                     "variable reference θ_d, the command θₘ and the joint angle of joints 1 and 4.",
                     plot_handshake(var, 0.0, change, "handshake, variable reference, before the pose change")),
        ReportFigure("fig-handshake-phase", "Handshake phase plots (paper Fig. 12)",
                     "Angle against velocity of joints 1 and 4 during the steady handshake: closed, nearly "
                     "circular orbits within a bounded range.",
                     plot_handshake_phase(var, 2.0, change, "handshake phase plots, before the pose change")),
        ReportFigure("fig-handshake-variable", "Pose change with a variable reference (paper Fig. 14)",
                     "The person lowers the hand at the dash-dotted line: θ_d follows the new pose (eq. 22), "
                     "so the external torque after the change stays small.",
                     plot_handshake(var, title="handshake with a variable reference angle")),
        ReportFigure("fig-handshake-fixed", "Pose change with a fixed reference (paper Fig. 15)",
                     "The same person motion with γ = 0 (fixed θ_d): the angles stay in the old range and the "
                     "external torque after the change is larger.",
                     plot_handshake(fix, title="handshake with a fixed reference angle")),
        ReportFigure("fig-handshake-phase-change", "Phase plots before and after the pose change (paper Fig. 16)",
                     "Joints 1 and 4 before (a, c) and after (b, d) the pose change; blue variable reference, "
                     "green fixed. With the variable reference the orbit moves to the new pose.",
                     plot_phase_change([var, fix])),
    ))


SCENARIO = Scenario(
    name="handshake", title="Handshake",
    summary="handshake (Fig. 11-16) at joints 1 and 4, the person lowering the hand at 8 s",
    run=run, goal=goal, key=key, section=section,
    figure_ids=("fig-handshake", "fig-handshake-phase", "fig-handshake-variable", "fig-handshake-fixed",
                "fig-handshake-phase-change"),
    options=(ScenarioOption("reference", "choice", "variable", "handshake: variable (eq. 22) or fixed.",
                            choices=("variable", "fixed")),),
    default_duration_s=20.0, quick_duration_s=12.0,
    # its metrics compare 2-8 s with 10 s on
    min_duration_s=11.0, min_duration_why="its pose change at 8 s is measured from 10 s on",
    demo_runs=({"reference": "variable"}, {"reference": "fixed"}),
)
