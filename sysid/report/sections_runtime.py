"""Runtime sections: the observer replay, the paper's interaction scenarios (Fig. 9, 11-16,
18-20) and the tick-to-tick roughness check of every scenario run."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from sysid.report.html import ReportFigure, Section, fmt, table
from sysid.report.scenario_runs import CHATTER_LIMIT_DEG_S, chatter
from sysid.report.sections import Context, kv

__all__ = ["observer_section", "scenario_sections"]


def observer_section(ctx: Context) -> Section:
    """The momentum observer replayed over a log."""
    from sysid.report.fig_runtime import plot_observer_replay

    if not ctx.inputs.replays:
        return Section("observer", "Observer replay", (ctx.note("no replay log (sysid replay -o) in the folder"),))
    parts: list[str | ReportFigure] = []
    for k, rep in enumerate(ctx.inputs.replays):
        meta = rep.dataset.metadata.get("replay", {})
        model = str(meta.get("model", "?"))
        model = model.split(":", 1)[0] + ":" + Path(model.split(":", 1)[1]).name if ":" in model else model
        events = rep.dataset.metadata.get("tau_ext") or []
        parts.append(kv([("log", f"{rep.path.name} (replay of {Path(str(meta.get('source', '?'))).name})"),
                          ("observer model", model), ("gain L [1/s]", fmt(meta.get("observer_gain"))),
                          ("RMS of τ̂ₑₓₜ over the log, pulses included [N·m]", fmt(meta.get("residual_rms"))),
                          ("tracking RMSE [N·m]", fmt(meta.get("tracking_rmse"))),
                          ("delay [ms]", fmt(1e3 * meta["delay_s"]) if "delay_s" in meta else "–"),
                          ("injected torque", "; ".join(f"{e.get('kind')} {e.get('joint')} {fmt(e.get('amplitude_Nm'))} "
                                                        f"N·m at {fmt(e.get('t0_s'))} s" for e in events) or "none")]))
        parts.append(ReportFigure("fig-observer-replay" if k == 0 else f"fig-observer-replay-{rep.path.stem}",
                                  f"Observer replay ({rep.path.name})",
                                  "The momentum observer (eq. 11-16) with the identified model over a recording "
                                  "with known torque pulses: away from the pulses τ̂ₑₓₜ is the model's residual, "
                                  "on them it should follow the injected torque with a lag of about 1/L.",
                                  plot_observer_replay(rep.dataset, title=f"observer replay of "
                                                       f"{Path(str(meta.get('source', '?'))).name}: model {model}, "
                                                       f"L = {fmt(meta.get('observer_gain'))} 1/s")))
    return Section("observer", "Observer replay", tuple(parts))


def _metric_table(runs: dict[str, Any], keys: list[tuple[str, str]]) -> str:
    rows = []
    for label, key in keys:
        rows.append([label] + [_metric(run.metrics, key) for run in runs.values()])
    return table(["metric"] + list(runs), rows)


def _metric(metrics: dict[str, Any], key: str) -> str:
    value = metrics.get(key)
    if isinstance(value, dict):
        return ", ".join(f"{k} {fmt(v, 3)}" for k, v in value.items())
    if isinstance(value, list):
        return ", ".join(fmt(v, 4) for v in value)
    return fmt(value)


def scenario_sections(ctx: Context) -> list[Section]:
    """Alpha (Fig. 9), handshake (Fig. 11, 12, 14-16) and hug (Fig. 18-20)."""
    from sysid.report.fig_hug import plot_hug, plot_hug_compare
    from sysid.report.fig_interaction import plot_alpha, plot_handshake, plot_handshake_phase, plot_phase_change

    sc = ctx.inputs.scenarios
    out = []
    if "alpha_on" in sc and "alpha_off" in sc:
        runs = {"without α": sc["alpha_off"], "with α": sc["alpha_on"]}
        out.append(Section("alpha", "Range switching (α)", (
            _metric_table(runs, [("overshoot above θᵤ [deg]", "overshoot_upper_deg"),
                                 ("overshoot below θₗ [deg]", "overshoot_lower_deg"),
                                 ("joint-4 range [deg]", "joint4_range_deg"), ("peak α", "peak_alpha")]),
            ReportFigure("fig-alpha", "Variable damping to reflect the workspace (paper Fig. 9)",
                         "The operator moves joint 4 up and down past θᵤ and θₗ. Without α (a) the admittance "
                         "follows the push past the bounds; with α (eq. 20) (b) the damping rises near them and "
                         "the motion stops close to the bounds.", plot_alpha(sc["alpha_off"], sc["alpha_on"])),
        )))
    else:
        out.append(Section("alpha", "Range switching (α)", (ctx.note("alpha runs with and without α missing"),)))
    var, fix = sc.get("handshake_variable"), sc.get("handshake_fixed")
    if var is not None and fix is not None:
        change = float(var.metrics.get("pose_change_s", 8.0))
        runs = {"variable reference": var, "fixed reference": fix}
        out.append(Section("handshake", "Handshake", (
            _metric_table(runs, [("mean |τ̂ₑₓₜ| before the pose change [N·m]", "mean_abs_tau_ext_before_pose_change"),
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
        )))
    else:
        out.append(Section("handshake", "Handshake", (ctx.note("handshake runs (variable and fixed) missing"),)))
    hugs = {k: r for k, r in sorted(sc.items(), key=lambda kv: -kv[1].spec.get("target_width", 0)) if k.startswith("hug_")}
    if hugs:
        parts: list[str | ReportFigure] = [_metric_table(
            {f"{r.spec['target_width']:g} m": r for r in hugs.values()},
            [("final angles [deg]", "final_angles_deg"), ("planned final [deg]", "planned_final_deg"),
             ("modification |planned − final| [deg]", "final_modification_deg"),
             ("final reference θ_d [deg]", "final_reference_deg"), ("peak |τ̂ₑₓₜ| [N·m]", "peak_abs_tau_ext_est")])]
        for k, run in enumerate(hugs.values()):
            width = float(run.spec["target_width"])
            parts.append(ReportFigure(f"fig-hug-{round(width * 1000)}mm",
                                      f"Hugging a {width:g} m body (paper Fig. {18 + k if k < 2 else '18-19'})",
                                      "(a) Contact torques estimated by the observer on joints 2 and 4 of both arms; "
                                      "(b) angle, command θₘ (dotted) and variable reference θ_d of each joint, with "
                                      "the planned final angle of Table 5.", plot_hug(run)))
        if len(hugs) >= 2:
            parts.append(ReportFigure("fig-hug-compare", "The two targets compared (paper Fig. 20)",
                                      "(a) The hands' paths seen from above with each body's outline; (b) how far the "
                                      "contact kept each joint from its planned final angle: more for the larger body.",
                                      plot_hug_compare({f"{r.spec['target_width']:g} m": r for r in hugs.values()})))
        else:
            parts.append(ctx.note("only one hug run: no comparison of targets"))
        out.append(Section("hug", "Hug", tuple(parts)))
    else:
        out.append(Section("hug", "Hug", (ctx.note("no hug runs in the folder"),)))
    rows, flagged = [], []
    for key, run in sorted(sc.items()):
        for joint, (value, when) in chatter(run).items():
            rows.append((key, joint, value, when, "jumps from tick to tick" if value > CHATTER_LIMIT_DEG_S else ""))
            if value > CHATTER_LIMIT_DEG_S:
                flagged.append(f"{key}: the velocity of {joint} jumps from tick to tick ({value:.1f} deg/s RMS "
                               f"around t = {when:.1f} s; see the roughness check)")
    if rows:
        ctx.warnings.extend(flagged)
        out.append(Section("roughness", "Tick-to-tick roughness check", (
            "<p class='note'>Worst 1-s RMS of θ̇ₖ − (θ̇ₖ₋₁ + θ̇ₖ₊₁)/2 of each admitted joint: a smooth motion "
            "gives a fraction of a deg/s; a velocity that alternates (the 10 ms loop oscillating at its Nyquist "
            "frequency) or steps from one tick to the next gives about the size of the jumps. Flagged above "
            f"{CHATTER_LIMIT_DEG_S:g} deg/s.</p>",
            table(["scenario", "joint", "worst RMS [deg/s]", "around t [s]", "flag"], rows,
                  row_classes=["flag" if r[-1] else "" for r in rows]))))
    return out
