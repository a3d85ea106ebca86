"""The hug (paper Fig. 18-20): from Table 5's initial to its final posture (minimum jerk, 3 s)
around a body of a given width; the contact keeps the arms from their planned final angles.

Metrics: ``final_modification_deg`` = |planned − final| per joint (larger for the larger body,
Fig. 20), the final angles and references, the peak estimated contact torque. Goal: the
observer sees the contact — the peak |τ̂_ext| over the admitted joints reaches the admittance's
lower torque threshold τ_min of eq. 19 (:data:`sysid.runtime.presets.TAU_MIN`).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np

from sysid.scenarios.spec import Goal, Scenario, ScenarioOption, ScenarioResult, ScenarioSpec

__all__ = ["DEMO_WIDTHS_M", "SCENARIO", "environment"]

#: The two bodies the demo hugs [m] (Fig. 18 and 19).
DEMO_WIDTHS_M = (0.5, 0.3)
_START_S, _MOVE_S = 1.0, 3.0


def run(spec: ScenarioSpec) -> ScenarioResult:
    """Simulate the hug around a body ``spec.target_width`` wide."""
    from sysid.kinematics.minjerk import minjerk_profile
    from sysid.runtime.human import BodyContact
    from sysid.runtime.presets import TABLE5_FINAL_DEG, TABLE5_INITIAL_DEG, preset
    from sysid.scenarios.harness import run_admitted, setup
    from sysid.scenarios.robot_joints import scenario_joints

    joints_of = scenario_joints(spec.robot, "hug")
    locked = {n: math.radians(v) for n, v in joints_of.locked_deg.items()}
    run_ = setup(spec, locked)
    table = preset("hug")
    names = joints_of.names
    joints = [replace(table[paper], name=name) for name, paper in joints_of.admitted]
    duration = spec.duration or SCENARIO.default_duration_s
    start, move = _START_S, _MOVE_S
    q_init = np.array([TABLE5_INITIAL_DEG[paper] for _, paper in joints_of.admitted])
    q_final = np.array([TABLE5_FINAL_DEG[paper] for _, paper in joints_of.admitted])

    def plan(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        x, xd, xdd = minjerk_profile(np.radians(q_init), np.radians(q_final), move, np.array([t - start]))
        return x[0], xd[0], xdd[0]

    body = BodyContact(run_.plant.truth.model, list(joints_of.contact_frames), width=spec.target_width)
    idx, log, warnings = run_admitted(run_, joints, names, joints_of.hold_deg, body, duration, plan)
    final = np.degrees(log.q[-1, list(idx)])
    modification = q_final - final
    metrics = {
        "target_width_m": spec.target_width,
        "final_modification_deg": dict(zip(names, map(float, np.abs(modification)))),
        "final_angles_deg": dict(zip(names, map(float, final))),
        "planned_final_deg": dict(zip(names, map(float, q_final))),
        "final_reference_deg": dict(zip(names, map(float, np.degrees(log.theta_d[-1])))),
        "peak_abs_tau_ext_est": dict(zip(names, map(float, np.max(np.abs(log.tau_ext_est[:, list(idx)]), axis=0)))),
    }
    return ScenarioResult(spec, metrics, log, run_.robot.joints, warnings, run_.robot)


def goal(spec: ScenarioSpec, metrics: dict) -> Goal:
    """The peak estimated contact torque reaches τ_min (eq. 19): the observer saw the body."""
    from sysid.runtime.presets import TAU_MIN

    peak = max(metrics["peak_abs_tau_ext_est"].values())
    return Goal("peak |τ̂_ext| of the admitted joints [N·m]", peak, TAU_MIN, ">=",
                "Fig. 18-19: the contact torque is estimated and moves the admittance (eq. 19's τ_min)")


def environment(spec: ScenarioSpec) -> tuple[list, list]:
    """The body as an environment ellipsoid (intended contact), with the width the run used."""
    from sysid.collision.scenario import body_shape
    from sysid.runtime.human import BodyContact

    defaults = BodyContact.__dataclass_fields__
    return [body_shape(spec.target_width, defaults["depth"].default, defaults["center_x"].default)], ["body"]


def key(spec: dict[str, Any]) -> str:
    """``hug_0.5``: the body width in metres."""
    return f"hug_{float(spec.get('target_width', 0.5)):g}"


def _figure_id(width: float) -> str:
    return f"fig-hug-{round(width * 1000)}mm"


def section(ctx: Any, runs: dict[str, Any]) -> Any:
    """Fig. 18-19 for each body (widest first) and Fig. 20 comparing them."""
    from sysid.scenarios.fig_hug import plot_hug, plot_hug_compare
    from sysid.render.html import ReportFigure, Section, metric_table

    hugs = {k: r for k, r in sorted(runs.items(), key=lambda kv: -kv[1].spec.get("target_width", 0))}
    if not hugs:
        return Section("hug", SCENARIO.title, (ctx.note("no hug runs in the folder"),))
    by_width = {f"{r.spec['target_width']:g} m": r for r in hugs.values()}
    parts: list[Any] = [metric_table(
        by_width,
        [("final angles [deg]", "final_angles_deg"), ("planned final [deg]", "planned_final_deg"),
         ("modification |planned − final| [deg]", "final_modification_deg"),
         ("final reference θ_d [deg]", "final_reference_deg"), ("peak |τ̂ₑₓₜ| [N·m]", "peak_abs_tau_ext_est")])]
    for k, run in enumerate(hugs.values()):
        width = float(run.spec["target_width"])
        parts.append(ReportFigure(_figure_id(width),
                                  f"Hugging a {width:g} m body (paper Fig. {18 + k if k < 2 else '18-19'})",
                                  "(a) Contact torques estimated by the observer on joints 2 and 4 of both arms; "
                                  "(b) angle, command θₘ (dotted) and variable reference θ_d of each joint, with "
                                  "the planned final angle of Table 5.", plot_hug(run)))
    if len(hugs) >= 2:
        parts.append(ReportFigure("fig-hug-compare", "The two targets compared (paper Fig. 20)",
                                  "(a) The hands' paths seen from above with each body's outline; (b) how far the "
                                  "contact kept each joint from its planned final angle: more for the larger body.",
                                  plot_hug_compare(by_width)))
    else:
        parts.append(ctx.note("only one hug run: no comparison of targets"))
    return Section("hug", SCENARIO.title, tuple(parts))


SCENARIO = Scenario(
    name="hug", title="Hug",
    summary="hug (Fig. 18-20): Table 5's motion of both arms around a body of --target-width",
    run=run, goal=goal, key=key, section=section, environment=environment,
    figure_ids=tuple(_figure_id(w) for w in DEMO_WIDTHS_M) + ("fig-hug-compare",),
    options=(ScenarioOption("target_width", "float", 0.5, "hug: body width in metres.", low=0.1, high=1.0, unit="m"),),
    default_duration_s=9.0, quick_duration_s=6.0,
    demo_runs=tuple({"target_width": w} for w in DEMO_WIDTHS_M),
)
