"""The report's sections, each built from what a run folder holds (:class:`RunInputs`).

A section whose data is missing says so in a note and adds a warning; it never fails the
report. Figure ids are listed in :data:`FIGURE_IDS` (the demo's report holds every one).
"""

from __future__ import annotations

import html
import math
from pathlib import Path
from typing import Any

import numpy as np

from sysid.report.analysis import (FittedModel, TorqueComparison, base_rows, compare_torque, fitted_model,
                                   parameter_rows, true_parameters)
from sysid.report.html import ReportFigure, Section, fmt, table
from sysid.report.inputs import RunInputs
from sysid.report.scenario_runs import CHATTER_LIMIT_DEG_S, chatter

__all__ = ["FIGURE_IDS", "Context", "identification_sections", "excitation_section", "observer_section",
           "provenance_section", "scenario_sections", "summary_section"]

#: The figures of a complete run (the demo's), in report order.
FIGURE_IDS: tuple[str, ...] = (
    "fig-excitation", "fig-excitation-spectrum", "fig-torque-train", "fig-torque-validation", "fig-residuals",
    "fig-rmse-noise", "fig-parameters", "fig-base-parameters", "fig-observer-replay", "fig-alpha", "fig-handshake",
    "fig-handshake-phase", "fig-handshake-variable", "fig-handshake-fixed", "fig-handshake-phase-change",
    "fig-hug-500mm", "fig-hug-300mm", "fig-hug-compare",
)


class Context:
    """What several sections share: the inputs, the rebuilt model, the torque comparisons, warnings."""

    def __init__(self, inputs: RunInputs) -> None:
        self.inputs = inputs
        self.warnings: list[str] = list(inputs.warnings)
        self.model: FittedModel | None = None
        self.comparisons: list[TorqueComparison] = []
        self.truth: np.ndarray | None = None
        if inputs.params is None:
            self.warnings.append("no params.json in the folder: identification sections are empty")
            return
        self.model = fitted_model(inputs.params)
        for rec in inputs.by_role("train") + inputs.by_role("validation"):
            self.comparisons.append(compare_torque(self.model, rec.dataset, rec.path.name, rec.role))
            if self.truth is None:
                self.truth = true_parameters(rec.dataset.metadata, self.model.regressor.names,
                                             self.model.robot.joints)

    def note(self, text: str) -> str:
        """A 'missing' note in the page, also listed among the warnings."""
        self.warnings.append(text)
        return f"<p class='note'>{html.escape(text)}</p>"


def _cards(items: list[tuple[str, str, str]]) -> str:
    cells = "".join(f"<div class='card'><div class='v {cls}'>{html.escape(value)}</div>"
                    f"<div class='k'>{html.escape(key)}</div></div>"
                    for key, value, cls in items)
    return f"<div class='cards'>{cells}</div>"


def _kv(rows: list[tuple[str, Any]]) -> str:
    return table(["item", "value"], [(k, v if isinstance(v, str) else fmt(v)) for k, v in rows], cls="kv")


def summary_section(ctx: Context) -> Section:
    """Key figures, the robot and the data."""
    p = ctx.inputs.params or {}
    fit = p.get("fit", {})
    cards: list[tuple[str, str, str]] = []
    if p:
        val = fit.get("validation") or [{}]
        consistent = fit.get("physically_consistent")
        cards += [("robot", p["robot"], ""), ("identified joints", str(len(p["joints"])), ""),
                  ("base parameters", str(len(p["base_parameters"]["names"])), ""),
                  ("condition number (fit)", fmt(fit.get("condition_number"), 3), ""),
                  ("RMSE train [N·m]", fmt(fit["train"]["rmse_total"], 3), ""),
                  ("RMSE validation [N·m]", fmt(val[0].get("rmse_total"), 3), ""),
                  ("solver", str(fit.get("solver", {}).get("status", "?")), ""),
                  ("physically consistent", "yes" if consistent else "no", "ok" if consistent else "bad")]
        floors = [c.noise_floor for c in ctx.comparisons if c.noise_floor is not None]
        if floors and ctx.comparisons:
            ratio = max(float(np.max(c.rmse / floors[0])) for c in ctx.comparisons)
            cards.append(("worst RMSE / noise floor", f"{ratio:.2f}×", "ok" if ratio < 1.5 else "bad"))
    for rep in ctx.inputs.replays[:1]:
        track = rep.dataset.metadata.get("replay", {}).get("tracking_rmse")
        if track is not None:
            cards.append(("observer tracking RMSE [N·m]", fmt(track, 3), ""))
    parts: list[str | ReportFigure] = [_cards(cards)]
    if p:
        locked = ", ".join(f"{k} = {v:g}°" for k, v in p.get("locked_joints_deg", {}).items()) or "none"
        terms = sorted({",".join(v) for v in p["friction_model"]["terms"].values()})
        parts.append(_kv([("robot", f"{p['robot']} ({p.get('robot_source', '')})"),
                          ("identified joints", ", ".join(p["joints"])), ("locked joints", locked),
                          ("links", ", ".join(p["links"])),
                          ("friction / motor terms", "; ".join(terms) + f" (Coulomb ε {p['friction_model']['coulomb_eps']:g} rad/s)"),
                          ("standard / base parameters", f"{len(p['parameters'])} / {len(p['base_parameters']['names'])}")]))
    rows = []
    recorded = {i.get("sha256") for i in fit.get("inputs", []) + fit.get("validation_inputs", [])}
    for rec in ctx.inputs.recordings + ctx.inputs.replays:
        ds, meta = rec.dataset, rec.dataset.metadata
        rows.append((rec.path.name, rec.role, ds.n_samples, f"{ds.duration:.2f}", f"{1 / ds.dt:g}",
                     f"{meta.get('source', '?')}, {fmt(meta.get('seed'))} / {fmt(meta.get('truth_seed'))}",
                     Path(str((meta.get("trajectory") or {}).get("source") or "–")).name,
                     str(len(meta.get("tau_ext") or [])), rec.sha256[:12] + "…",
                     "yes" if rec.sha256 in recorded else "–"))
    if rows:
        parts.append("<h3>Recordings</h3>" + table(
            ["file", "role", "samples", "duration [s]", "rate [Hz]", "source, noise / truth seed", "trajectory",
             "τ_ext events", "sha256", "fit input"], rows))
    runs = sorted(ctx.inputs.scenarios.items())
    if runs:
        parts.append("<h3>Scenario logs</h3>" + table(
            ["file", "scenario", "samples", "duration [s]", "observer model", "gain L [1/s]", "noise seed",
             "admittance CSV"],
            [(Path(r.source).name, key, r.t.size, f"{r.t[-1] - r.t[0]:.2f}",
              str(r.spec.get("model")) + (f" ({Path(str(r.spec['params'])).name})" if r.spec.get("params") else ""),
              fmt(r.spec.get("observer_gain")), fmt(r.spec.get("seed")), "yes" if r.theta_d is not None else "no")
             for key, r in runs]))
    return Section("summary", "Robot and data", tuple(parts))


def excitation_section(ctx: Context) -> Section:
    """The excitation trajectories and their spectrum."""
    from sysid.report.fig_excitation import plot_excitation, plot_excitation_spectrum

    ex = ctx.inputs.excitations
    if not ex:
        return Section("excitation", "Excitation", (ctx.note("no traj.json/traj.csv in the folder: no excitation figures"),))
    rows = []
    for preset, e in ex.items():
        m = e.meta
        opt = m.get("optimization") or {}
        usage = m.get("limits_check", {}).get("usage", {})
        worst = max((max(v for v in u.values() if v is not None) for u in usage.values()), default=math.nan)
        rows.append((preset, fmt(m.get("condition_number")), fmt(m.get("log_det_information")),
                     fmt(m.get("duration_s")), m.get("window", {}).get("periods", "–"),
                     fmt(m["coefficients"]["omega_f"]), m["coefficients"]["n_harmonics"],
                     f"{100 * worst:.0f} %", "yes" if m.get("limits_ok") else "no",
                     f"{opt.get('status', '–')}" + (f", {opt.get('iterations')} it., {opt.get('total_s', 0):.1f} s"
                                                    if opt else "")))
    first = next(iter(ex.values()))
    limits = first.meta.get("limits_check", {}).get("limits", {})
    trajectories = {p: e.trajectory for p, e in ex.items()}
    series = {p: (e.meta["window"]["series_offset_s"], e.meta["window"]["series_end_s"]) for p, e in ex.items()}
    omega = {p: e.meta["coefficients"]["omega_f"] for p, e in ex.items()}
    nh = {p: e.meta["coefficients"]["n_harmonics"] for p, e in ex.items()}
    return Section("excitation", "Excitation", (
        table(["preset", "condition number", "log det info", "duration [s]", "periods", "ω_f [rad/s]", "N",
               "peak share of a limit", "limits ok", "optimiser"], rows),
        ReportFigure("fig-excitation", "Excitation trajectories",
                     "Position and velocity of each identified joint for every preset, in degrees; dashed red: "
                     "the joint's position and velocity limits. Both start and end at rest (quintic blends).",
                     plot_excitation(trajectories, limits)),
        ReportFigure("fig-excitation-spectrum", "Excitation spectrum",
                     "Amplitude spectrum of the joint positions over the periodic part (whole periods, so the "
                     "energy sits on the harmonics l·ω_f/2π, grey lines). A lower base-regressor condition number "
                     "means the parameters are excited more evenly.",
                     plot_excitation_spectrum(trajectories, omega, series, nh)),
    ))


def identification_sections(ctx: Context) -> list[Section]:
    """The fit: settings, Fig. 2 per recording, residuals, RMSE against noise, the parameter tables."""
    from sysid.report.fig_fit import (plot_base_parameters, plot_parameters, plot_residuals, plot_rmse_noise,
                                      plot_torque_fit)

    p = ctx.inputs.params
    if p is None:
        return [Section("identification", "Identification", (ctx.note("no params.json: nothing identified"),))]
    fit = p["fit"]
    pre = fit.get("preprocessing", {})
    reg = fit.get("regularization", {})
    solver = fit.get("solver", {})
    cost = fit.get("consistency_cost", {})
    settings = _kv([
        ("solver", f"{solver.get('name')}: {solver.get('status')} (KKT residual {fmt(solver.get('kkt_residual'), 2)})"),
        ("base-regressor condition number", fmt(fit.get("condition_number"))),
        ("samples used", fmt(fit.get("n_samples"))), ("bounds", str(fit.get("bounds", {}).get("description", "?"))),
        ("weighting", str(fit.get("weighting"))), ("consistency", str(fit.get("consistency_mode"))),
        ("cost of consistency (LMI fit, RMSE increase)", f"{fmt(cost.get('rmse_increase'), 3)} N·m"),
        ("regularisation", f"{fmt(reg.get('relative'), 2)} relative ({reg.get('directions')} unidentifiable "
                           f"directions pulled to nominal)"),
        ("preprocessing", f"{pre.get('filter')}, cut-off {fmt(pre.get('cutoff_hz'))} Hz, velocity "
                          f"{pre.get('velocity')}, torque filtering {pre.get('torque')}, decimate {pre.get('decimate')}, "
                          f"trim {pre.get('trim_samples_each_end')} samples each end"),
    ])
    parts: list[str | ReportFigure] = [settings]
    comps = ctx.comparisons
    joints = tuple(p["joints"])
    if comps:
        rows = []
        for i, j in enumerate(joints):
            row: list[Any] = [j]
            for c in comps:
                row += [c.rmse[i], c.rmse[i] / c.noise_floor[i] if c.noise_floor is not None else math.nan]
            row.append(comps[0].noise_floor[i] if comps[0].noise_floor is not None else math.nan)
            rows.append(row)
        header = ["joint"] + [h for c in comps for h in (f"RMSE {c.role} [N·m]", f"{c.role} / floor")] + ["noise floor [N·m]"]
        parts.append(table(header, rows))
        for c in comps:
            parts.append(ReportFigure(
                f"fig-torque-{c.role}", f"Measured against estimated torque, {c.role} ({c.label})",
                "The paper's Fig. 2: grey, motor torque N·K·I from the measured current; blue, the identified "
                "model's torque at the filtered joint states (the samples the fit uses). Titles give each "
                "joint's RMSE and the noise floor N·K·σ_I of the current sensor.", plot_torque_fit(c)))
        parts.append(ReportFigure("fig-residuals", "Residual distributions",
                                  "Histogram of measured − estimated torque per joint; black: the normal density of "
                                  "the current noise. Residuals as narrow as it and centred are noise; wider, skewed "
                                  "or shifted ones are model error.", plot_residuals(comps)))
        parts.append(ReportFigure("fig-rmse-noise", "RMSE against the noise floor",
                                  "Per-joint RMSE of each recording beside the noise floor (dark bars); the "
                                  "labels give RMSE/floor.", plot_rmse_noise(comps)))
    else:
        parts.append(ctx.note("the fit's recordings are not in the folder: no torque figures"))
    identification = Section("identification", "Identification", tuple(parts))

    rows = parameter_rows(p, ctx.truth)
    flagged = [r for r in rows if r.at_bound]
    cons = fit.get("consistency", [])
    bad = [c["link"] for c in cons if not c["consistent"]]
    pparts: list[str | ReportFigure] = [
        "<h3>Physical consistency per link</h3>",
        table(["link", "consistent", "min eigenvalue of pseudo-inertia", "max eigenvalue"],
              [(c["link"], "yes" if c["consistent"] else "NO", c["min_eigenvalue"], c["max_eigenvalue"]) for c in cons],
              row_classes=["" if c["consistent"] else "flag" for c in cons]),
        f"<p class='{'bad' if bad else 'ok'}'>" + (f"Not physically consistent: {', '.join(bad)} "
                                                    "(refit with --consistency lmi)." if bad else
                                                    "Every link is physically consistent.") + "</p>",
        ReportFigure("fig-parameters", "Standard parameters within their bounds",
                     f"(a) Each inertial parameter's identified value placed in its bounds (0 lower, 1 upper); "
                     f"{len(flagged)} at a bound (red); crosses: the simulated robot's true value. Standard "
                     "parameters are not all identifiable: only the base combinations below are, the rest is pulled "
                     "toward nominal, so dots at 0.5 far from their cross are expected. (b) Friction (bounded below "
                     "only) as value/nominal with ±2σ.", plot_parameters(rows)),
        "<h3>Standard parameters</h3><div class='scroll'>" + table(
            ["parameter", "nominal", "identified", "true (sim)", "lower", "upper", "std", "flag"],
            [(r.name, r.nominal, r.value, r.true, r.lower, r.upper, r.std, f"at {r.at_bound} bound" if r.at_bound
              else "") for r in rows], row_classes=["flag" if r.at_bound else "" for r in rows]) + "</div>",
    ]
    brows = base_rows(p, ctx.truth)
    pparts.append(ReportFigure("fig-base-parameters", "Base parameters: uncertainty and error",
                               "Relative standard deviation of each base parameter from σ²(WᵀW)⁻¹, and for simulated "
                               "data the error against the simulated robot's true combination in standard "
                               "deviations.", plot_base_parameters(brows)))
    flags = [", ".join(f for f, on in (("poorly identified (rel. std > 100 %)", b.rel_std_percent > 100),
                                       ("error > 3σ", abs(b.error_sigma) > 3)) if on) for b in brows]
    pparts.append("<h3>Base parameters</h3><div class='scroll'>" + table(
        ["base parameter", "combination", "identified", "std", "rel. std [%]", "true (sim)", "error / σ", "flag"],
        [(b.name, b.combination, b.value, b.std, b.rel_std_percent, b.true, b.error_sigma, f)
         for b, f in zip(brows, flags)], row_classes=["flag" if f else "" for f in flags]) + "</div>")
    return [identification, Section("parameters", "Parameters", tuple(pparts))]


def observer_section(ctx: Context) -> Section:
    """The momentum observer replayed over a log."""
    from sysid.report.fig_observer import plot_observer_replay

    if not ctx.inputs.replays:
        return Section("observer", "Observer replay", (ctx.note("no replay log (sysid replay -o) in the folder"),))
    parts: list[str | ReportFigure] = []
    for k, rep in enumerate(ctx.inputs.replays):
        meta = rep.dataset.metadata.get("replay", {})
        model = str(meta.get("model", "?"))
        model = model.split(":", 1)[0] + ":" + Path(model.split(":", 1)[1]).name if ":" in model else model
        events = rep.dataset.metadata.get("tau_ext") or []
        parts.append(_kv([("log", f"{rep.path.name} (replay of {Path(str(meta.get('source', '?'))).name})"),
                          ("observer model", model), ("gain L [1/s]", fmt(meta.get("observer_gain"))),
                          ("RMS of τ̂_ext over the log, pulses included [N·m]", fmt(meta.get("residual_rms"))),
                          ("tracking RMSE [N·m]", fmt(meta.get("tracking_rmse"))),
                          ("delay [ms]", fmt(1e3 * meta["delay_s"]) if "delay_s" in meta else "–"),
                          ("injected torque", "; ".join(f"{e.get('kind')} {e.get('joint')} {fmt(e.get('amplitude_Nm'))} "
                                                        f"N·m at {fmt(e.get('t0_s'))} s" for e in events) or "none")]))
        parts.append(ReportFigure("fig-observer-replay" if k == 0 else f"fig-observer-replay-{rep.path.stem}",
                                  f"Observer replay ({rep.path.name})",
                                  "The momentum observer (eq. 11-16) with the identified model over a recording "
                                  "with known torque pulses: away from the pulses τ̂_ext is the model's residual, "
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
            _metric_table(runs, [("overshoot above θ_u [deg]", "overshoot_upper_deg"),
                                 ("overshoot below θ_l [deg]", "overshoot_lower_deg"),
                                 ("joint-4 range [deg]", "joint4_range_deg"), ("peak α", "peak_alpha")]),
            ReportFigure("fig-alpha", "Variable damping to reflect the workspace (paper Fig. 9)",
                         "The operator moves joint 4 up and down past θ_u and θ_l. Without α (a) the admittance "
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
            _metric_table(runs, [("mean |τ̂_ext| before the pose change [N·m]", "mean_abs_tau_ext_before_pose_change"),
                                 ("mean |τ̂_ext| after the pose change [N·m]", "mean_abs_tau_ext_after_pose_change"),
                                 ("per joint after [N·m]", "mean_abs_tau_ext_after_pose_change_per_joint"),
                                 ("mean |τ_ext| true after [N·m]", "mean_abs_tau_ext_true_after_pose_change"),
                                 ("final reference θ_d [deg]", "final_reference_deg")]),
            ReportFigure("fig-handshake", "Handshake (paper Fig. 11)",
                         "Before the pose change: (a) the person's torque estimated by the observer, (b) the "
                         "variable reference θ_d, the command θ_m and the joint angle of joints 1 and 4.",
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
             ("final reference θ_d [deg]", "final_reference_deg"), ("peak |τ̂_ext| [N·m]", "peak_abs_tau_ext_est")])]
        for k, run in enumerate(hugs.values()):
            width = float(run.spec["target_width"])
            parts.append(ReportFigure(f"fig-hug-{round(width * 1000)}mm",
                                      f"Hugging a {width:g} m body (paper Fig. {18 + k if k < 2 else '18-19'})",
                                      "(a) Contact torques estimated by the observer on joints 2 and 4 of both arms; "
                                      "(b) angle, command θ_m (dotted) and variable reference θ_d of each joint, with "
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
            rows.append((key, joint, value, when, "loop-rate oscillation" if value > CHATTER_LIMIT_DEG_S else ""))
            if value > CHATTER_LIMIT_DEG_S:
                flagged.append(f"{key}: {joint} oscillates at the loop rate ({value:.1f} deg/s RMS around "
                               f"t = {when:.1f} s)")
    if rows:
        ctx.warnings.extend(flagged)
        out.append(Section("chatter", "Loop-rate oscillation check", (
            "<p class='note'>Worst 1-s RMS of θ̇_k − (θ̇_{k−1} + θ̇_{k+1})/2 of each admitted joint: a smooth motion "
            f"gives a fraction of a deg/s, a velocity alternating from one 10 ms tick to the next gives its "
            f"amplitude. Flagged above {CHATTER_LIMIT_DEG_S:g} deg/s.</p>",
            table(["scenario", "joint", "worst RMS [deg/s]", "around t [s]", "flag"], rows,
                  row_classes=["flag" if r[-1] else "" for r in rows]))))
    return out


def provenance_section(ctx: Context, generated: str) -> Section:
    """Settings, inputs' sha256, timings, environment, and every warning."""
    p = ctx.inputs.params or {}
    fit = p.get("fit", {})
    parts: list[str | ReportFigure] = []
    inputs = fit.get("inputs", []) + fit.get("validation_inputs", [])
    if inputs:
        parts.append("<h3>Inputs of the fit</h3>" + table(
            ["file", "role", "sha256", "samples raw / used"],
            [(Path(i["path"]).name, "train" if i in fit.get("inputs", []) else "validation", i["sha256"],
              f"{i.get('samples_raw')} / {i.get('samples_used')}") for i in inputs]))
    man = ctx.inputs.manifest
    if man:
        settings = man.get("settings", {})
        parts.append("<h3>Demo settings</h3>" + _kv([(k, str(v)) for k, v in settings.items()]))
        stages = man.get("stages", [])
        parts.append("<h3>Stage wall times</h3>" + table(
            ["stage", "what", "wall time [s]"],
            [(s["name"], s["label"], s["seconds"]) for s in stages] +
            [("total", "", sum(s["seconds"] for s in stages))]))
        env = man.get("environment", {})
        parts.append("<h3>Environment</h3>" + _kv(
            [(k, str(v)) for k, v in env.get("versions", {}).items()] +
            [("platform", str(env.get("platform"))), ("CPUs", str(env.get("cpu_count"))),
             ("run created (UTC)", str(man.get("created_utc")))]))
    parts.append(f"<p class='note'>Report generated {generated} from {ctx.inputs.folder.name}/.</p>")
    stage_warnings = [w for w in (man or {}).get("warnings", []) if not w.startswith(("fit:", "report:"))]
    all_warnings = [f"fit: {w}" for w in fit.get("warnings", [])] + stage_warnings + ctx.warnings
    parts.append("<h3>Warnings</h3>" + ("<ul class='warn'>" + "".join(f"<li>{html.escape(w)}</li>" for w in all_warnings) + "</ul>"
                                        if all_warnings else "<p class='ok'>none</p>"))
    return Section("provenance", "Settings, provenance and warnings", tuple(parts))
