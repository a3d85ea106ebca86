"""The report's common sections (summary, excitation, provenance) and what every section shares.

Identification sections are in :mod:`sysid.report.sections_fit`, observer and scenario
sections in :mod:`sysid.report.sections_runtime`. Each is built from what a run folder holds
(:class:`RunInputs`).

A section whose data is missing says so in a note and adds a warning; it never fails the
report. Figure ids are listed in :data:`FIGURE_IDS` (the demo's report holds every one).
"""

from __future__ import annotations

import html
import math
from pathlib import Path
from typing import Any

import numpy as np

from sysid.regressor.friction import TERM_BY_NAME
from sysid.report.analysis import FittedModel, TorqueComparison, compare_torque, fitted_model, true_parameters
from sysid.render.html import ReportFigure, Section, fmt, table
from sysid.report.inputs import RunInputs
from sysid.scenarios.registry import figure_ids as scenario_figure_ids

__all__ = ["FIGURE_IDS", "Context", "all_warnings", "cards_html", "excitation_section", "kv", "provenance_section",
           "summary_section", "warnings_html", "warnings_summary"]

#: The figures of a complete run (the demo's), in report order: the stages', then each registered
#: scenario's (:func:`sysid.scenarios.figure_ids`, the built-in scenarios at import).
FIGURE_IDS: tuple[str, ...] = (
    "fig-excitation", "fig-excitation-spectrum", "fig-clearance", "fig-closest-pose", "fig-preprocessing", "fig-torque-train", "fig-torque-validation", "fig-residuals",
    "fig-rmse-noise", "fig-parameters", "fig-base-parameters", "fig-identifiability", "fig-observer-replay",
) + scenario_figure_ids()


class Context:
    """What several sections share: the inputs, the rebuilt model, the torque comparisons, warnings."""

    def __init__(self, inputs: RunInputs) -> None:
        self.inputs = inputs
        self.warnings: list[str] = list(inputs.warnings)
        self.omitted_figures: dict[str, str] = {}
        self.model: FittedModel | None = None
        self.comparisons: list[TorqueComparison] = []
        self.truth: np.ndarray | None = None
        if inputs.params is None:
            self.warnings.append("no params.json in the folder: identification sections are empty")
            return
        self.model = fitted_model(inputs.params)
        missing = self.model.identified.missing_motors()
        if missing:
            from sysid.regressor.identified_drives import no_motors_message

            self.warnings.append(no_motors_message(missing, "params.json (the fit)"))
        for rec in inputs.by_role("train") + inputs.by_role("validation"):
            self.comparisons.append(compare_torque(self.model, rec.dataset, rec.path.name, rec.role))
            if self.truth is None:
                self.truth = true_parameters(rec.dataset.metadata, self.model.regressor.names,
                                             self.model.robot.joints)

    def note(self, text: str) -> str:
        """A 'missing' note in the page, also listed among the warnings."""
        self.warnings.append(text)
        return f"<p class='note'>{html.escape(text)}</p>"

    def omitted(self, figure_id: str, reason: str) -> str:
        """A figure left out because it has nothing to show: one line in its place saying why (not a
        warning: nothing is missing). Listed in :attr:`omitted_figures`."""
        self.omitted_figures[figure_id] = reason
        return f"<p class='note' id='{html.escape(figure_id)}-omitted'>Figure left out: {html.escape(reason)}.</p>"


def cards_html(items: list[tuple[str, str, str]]) -> str:
    cells = "".join(f"<div class='card'><div class='v {cls}'>{html.escape(value)}</div>"
                    f"<div class='k'>{html.escape(key)}</div></div>"
                    for key, value, cls in items)
    return f"<div class='cards'>{cells}</div>"


def kv(rows: list[tuple[str, Any]]) -> str:
    return table(["item", "value"], [(k, v if isinstance(v, str) else fmt(v)) for k, v in rows], cls="kv")


def summary_section(ctx: Context) -> Section:
    """Key figures, the robot and the data."""
    p = ctx.inputs.params or {}
    fit = p.get("fit", {})
    cards: list[tuple[str, str, str]] = []
    if p:
        val = fit.get("validation") or [{}]
        consistent = fit.get("physically_consistent")
        m = ctx.model.identified
        cards += [("robot", m.robot_name, ""), ("identified joints", str(len(m.joints)), ""),
                  ("base parameters", str(len(m.base.names)), ""),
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
    parts: list[str | ReportFigure] = [cards_html(cards)]
    if p:
        m = ctx.model.identified
        locked = ", ".join(f"{k} = {v:g}°" for k, v in (m.locked_joints_deg or {}).items()) or "none"
        terms = sorted({", ".join(f"{TERM_BY_NAME[t].label} {t} [{TERM_BY_NAME[t].unit}]" for t in v)
                        for v in m.friction_terms.values()})
        shapes = f"Coulomb ε {m.coulomb_eps:g} rad/s" + (f", Stribeck vs {m.stribeck_velocity:g} rad/s"
                                                       if m.stribeck_velocity is not None else "")
        parts.append(kv([("robot", f"{m.robot_name} ({m.robot_source or ''})"),
                          ("identified joints", ", ".join(m.joints)), ("locked joints", locked),
                          ("links", ", ".join(m.links)),
                          ("friction / motor terms", "; ".join(terms) + f" ({shapes})"),
                          ("standard / base parameters", f"{len(m.names)} / {len(m.base.names)}")]))
    rows = []
    recorded = {i.get("sha256") for i in fit.get("inputs", []) + fit.get("validation_inputs", [])}
    for rec in ctx.inputs.recordings + ctx.inputs.replays:
        ds, meta = rec.dataset, rec.dataset.metadata
        rows.append((rec.path.name, rec.role, ds.n_samples, f"{ds.duration:.2f}", f"{1 / ds.dt:g}",
                     f"{meta.get('source', '?')}, {fmt(meta.get('seed'))} / {fmt(meta.get('truth_seed'))}",
                     _trajectory_of(ctx, rec),
                     str(len(meta.get("tau_ext") or [])), rec.sha256[:12] + "…",
                     "yes" if rec.sha256 in recorded else "–"))
    if rows:
        parts.append("<h3>Recordings</h3>" + table(
            ["file", "role", "samples", "duration [s]", "rate [Hz]", "source, noise / truth seed", "trajectory",
             "τₑₓₜ events", "sha256", "fit input"], rows))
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


def _trajectory_of(ctx: Context, rec) -> str:
    """The folder's trajectory a recording was made from (matched by sha256), else the name it was
    recorded from and that it is not in the folder."""
    recorded = rec.dataset.metadata.get("trajectory") or {}
    matched = [e.path.name for e in ctx.inputs.excitations.values() if e.sha256 and e.sha256 == recorded.get("sha256")]
    if matched:
        return matched[0]
    source = recorded.get("source")
    return f"{Path(str(source)).name} (not in the folder)" if source else "–"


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
                                                    if opt else ""),
                     e.path.name, ", ".join(r.path.name for r in ctx.inputs.recorded_from(e)) or "–"))
    first = next(iter(ex.values()))
    limits = first.meta.get("limits_check", {}).get("limits", {})
    trajectories = {p: e.trajectory for p, e in ex.items()}
    series = {p: (e.meta["window"]["series_offset_s"], e.meta["window"]["series_end_s"]) for p, e in ex.items()}
    omega = {p: e.meta["coefficients"]["omega_f"] for p, e in ex.items()}
    nh = {p: e.meta["coefficients"]["n_harmonics"] for p, e in ex.items()}
    return Section("excitation", "Excitation", (
        table(["preset", "condition number", "log det info", "duration [s]", "periods", "ω_f [rad/s]", "N",
               "peak share of a limit", "limits ok", "optimiser", "file", "recorded as (sha256 match)"], rows),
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
        parts.append("<h3>Demo settings</h3>" + kv([(k, str(v)) for k, v in settings.items()]))
        stages = man.get("stages", [])
        parts.append("<h3>Stage wall times</h3>" + table(
            ["stage", "what", "wall time [s]"],
            [(s["name"], s["label"], s["seconds"]) for s in stages] +
            [("total", "", sum(s["seconds"] for s in stages))]))
        env = man.get("environment", {})
        parts.append("<h3>Environment</h3>" + kv(
            [(k, str(v)) for k, v in env.get("versions", {}).items()] +
            [("platform", str(env.get("platform"))), ("CPUs", str(env.get("cpu_count"))),
             ("run created (UTC)", str(man.get("created_utc")))]))
    parts.append(f"<p class='note'>Report generated {generated} from {html.escape(str(ctx.inputs.folder.resolve()))}"
                 "/.</p>")
    parts.append("<h3>Warnings</h3>" + warnings_html(all_warnings(ctx)))
    return Section("provenance", "Settings, provenance and warnings", tuple(parts))


def all_warnings(ctx: Context) -> list[str]:
    """Every warning of the run: the fit's, the demo stages', the report's own."""
    fit = (ctx.inputs.params or {}).get("fit", {})
    stage = [w for w in (ctx.inputs.manifest or {}).get("warnings", []) if not w.startswith(("fit:", "report:"))]
    return [f"fit: {w}" for w in fit.get("warnings", [])] + stage + ctx.warnings


def warnings_html(warnings: list[str]) -> str:
    """The warnings as a list, or 'none'."""
    if not warnings:
        return "<p class='ok'>none</p>"
    return "<ul class='warn'>" + "".join(f"<li>{html.escape(w)}</li>" for w in warnings) + "</ul>"


def warnings_summary(ctx: Context) -> str:
    """The box at the top of the report: how many warnings, the first few, a link to all of them."""
    warnings = all_warnings(ctx)
    if not warnings:
        return "<p class='ok'>No warnings.</p>"
    head = warnings[:5]
    more = (f" <a href='#provenance'>{len(warnings) - len(head)} more under Warnings below</a>."
            if len(warnings) > len(head) else "")
    return (f"<div class='warnbox'><b>{len(warnings)} warning(s)</b>{more}" + warnings_html(head) + "</div>")
