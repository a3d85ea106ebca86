"""Identification sections: the fit's settings, Fig. 2 per recording, residuals, RMSE against
the noise floor, physical consistency and the parameter tables."""

from __future__ import annotations

import html
import math
from typing import Any

from sysid.report.analysis import base_rows, parameter_rows
from sysid.render.html import ReportFigure, Section, fmt, table
from sysid.report.sections import Context, kv

__all__ = ["identification_sections", "table_warnings"]


def _names(items: list[str], most: int = 6) -> str:
    return ", ".join(items[:most]) + (f" and {len(items) - most} more" if len(items) > most else "")


def _richer(used_presets: set[str]) -> str:
    """What narrows poorly identified parameters, not recommending the preset already used."""
    if "optimized" in used_presets:
        return ("the training data already came from the optimized preset: a longer recording (sysid excite "
                "--periods), more recordings fitted together, or more optimiser iterations (--max-iter) narrow them")
    return "a richer excitation (sysid excite --preset optimized) or a longer recording narrows them"


def table_warnings(at_bound: list, base: list, inconsistent: list[str], used_presets: set[str] = frozenset()) -> list[str]:
    """One warning per kind of flag the parameter tables raise, so the warnings box never says
    'none' beside a red row (4 rows off by > 3σ and ~10 with std > 100 % under 'none').

    Args:
        at_bound: standard-parameter rows at a bound. base: every base-parameter row.
        inconsistent: links that are not physically consistent.
        used_presets: the excitation presets the training recordings came from (the hint does
            not recommend one of them).
    """
    out = []
    if at_bound:
        out.append(f"{len(at_bound)} standard parameter(s) at a bound of the QP: {_names([r.name for r in at_bound])}; "
                   "widen --bounds if the data pulls them there")
    poor = [b for b in base if b.rel_std_percent > 100]
    if poor:
        out.append(f"{len(poor)} base parameter(s) poorly identified (rel. std > 100 %): {_names([b.name for b in poor])}; "
                   + _richer(set(used_presets)))
    off = sorted((b for b in base if abs(b.error_sigma) > 3), key=lambda b: -abs(b.error_sigma))
    if off:
        out.append(f"{len(off)} base parameter(s) more than 3σ from the simulated truth (largest "
                   f"{abs(off[0].error_sigma):.2f}σ at {off[0].name}): {_names([b.name for b in off])}")
    if inconsistent:
        out.append(f"{len(inconsistent)} link(s) not physically consistent: {_names(inconsistent)}; refit with "
                   "--consistency lmi")
    return out


def _parameter_figure(ctx: Context, rows: list, flagged: list) -> ReportFigure | str:
    """Figure 11: the panels that have something to show; what is left out said in the caption,
    or in one line instead of the figure when nothing is left."""
    from sysid.report.fig_fit import parameter_groups, plot_parameters

    groups = parameter_groups(rows)
    figure = plot_parameters(rows)
    if figure is None:
        return ctx.omitted("fig-parameters", "Standard parameters within their bounds: "
                           + "; ".join(groups.left_out or ("no parameter to draw",)))
    panels = []
    if groups.boxed:
        panels.append(f"each parameter between two bounds placed in them (0 lower, 1 upper); {len(flagged)} at a "
                      "bound (red); crosses: the simulated robot's true value. Standard parameters are not all "
                      "identifiable: only the base combinations below are, the rest is pulled toward nominal, so "
                      "dots at 0.5 far from their cross are expected")
    if groups.one_sided:
        panels.append("parameters bounded on one side only (friction, armature) as value/nominal with ±2σ")
    caption = " ".join(f"({'ab'[k]}) {text}." for k, text in enumerate(panels))
    if groups.left_out:
        caption += " Not drawn: " + "; ".join(groups.left_out) + "."
    return ReportFigure("fig-parameters", "Standard parameters within their bounds", caption, figure)


def _delay_text(delay: dict | None, pre: dict) -> str:
    """The delay row of the fit's settings: its value [ms] and how it was chosen."""
    if not delay:  # a params.json from before the delay existed
        return f"{fmt(1e3 * float(pre.get('delay_s', 0.0)), 3)} ms"
    return f"{fmt(1e3 * float(delay.get('delay_s', 0.0)), 3)} ms ({delay.get('how')}: {delay.get('reason', '')})"


def _delay_parts(delay: dict | None) -> list[str]:
    """``--delay auto``: every delay tried and its cross-validated score, as in params.json's fit.delay."""
    if not delay or not delay.get("scores_rmse_Nm"):
        return []
    rows = [[f"{1e3 * float(d):.3f}", math.nan if v is None else v,
             "chosen" if float(d) == float(delay.get("delay_s", 0.0)) else ""]
            for d, v in sorted(delay["scores_rmse_Nm"].items(), key=lambda kv: float(kv[0]))]
    return [f"<h3>Delay of the torque chosen by cross-validation ({delay.get('folds')} folds)</h3>"
            f"<p>{html.escape(str(delay.get('reason', '')))}</p>", table(["delay [ms]", "CV RMSE [N·m]", ""], rows)]


def identification_sections(ctx: Context) -> list[Section]:
    """The fit: settings, Fig. 2 per recording, residuals, RMSE against noise, the parameter tables."""
    from sysid.report.fig_fit import plot_base_parameters, plot_residuals, plot_rmse_noise, plot_torque_fit

    p = ctx.inputs.params
    if p is None:
        return [Section("identification", "Identification", (ctx.note("no params.json: nothing identified"),))]
    fit = p["fit"]
    pre = fit.get("preprocessing", {})
    reg = fit.get("regularization", {})
    solver = fit.get("solver", {})
    cost = fit.get("consistency_cost", {})
    settings = kv([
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
        ("delay of the torque behind the kinematics", _delay_text(fit.get("delay"), pre)),
    ])
    parts: list[str | ReportFigure] = [settings, *_delay_parts(fit.get("delay"))]
    choice = fit.get("selection", {}).get("friction")
    if choice and "scores_rmse_Nm" in choice:  # --friction auto: the set per joint and every candidate's score
        sets = list(next(iter(choice["scores_rmse_Nm"].values())))
        parts.append(f"<h3>Friction chosen by cross-validation ({choice['folds']} folds)</h3><p>{choice['reason']}</p>")
        parts.append(table(["joint", "chosen"] + [f"{s} [N·m]" for s in sets],
                           [[j, choice["chosen"][j]] + [math.nan if v is None else v for v in scores.values()]
                            for j, scores in choice["scores_rmse_Nm"].items()]))
    train = ctx.inputs.by_role("train")
    if train and getattr(train[0].dataset, "tau", None) is not None:
        from sysid.report.fig_preprocessing import plot_preprocessing

        ds = train[0].dataset
        selection = fit.get("selection", {})
        from sysid.report.fig_preprocessing import cutoff_scores

        relative = "scores_relative" in selection  # the entropic prior's choice: relative errors
        scores = selection.get("scores_relative" if relative else "scores_rmse_Nm") or {}
        what = "relative error" if relative else "RMSE"
        compared = len(cutoff_scores(scores)) > 1
        caption = (f"(a) Amplitude spectra of {train[0].path.name}: joint positions [deg] and measured torque "
                   "[N·m], the largest over joints; the excitation is the band where the positions stand "
                   "above their floor, the torque's flat tail is noise. Solid: the cut-off of the fit")
        caption += (f"; dotted: the other candidates. (b) Each candidate's cross-validated {what} on held-out "
                    f"{selection.get('fold_kind', 'folds')} of the training data (its best prior), as in "
                    "params.json's fit.selection." if compared else
                    " (given, not chosen: no candidate cut-offs were compared).")
        parts.append(ReportFigure(
            "fig-preprocessing", "Preprocessing chosen from the data" if compared else "Preprocessing", caption,
            plot_preprocessing(ds.t, ds.q, ds.tau, pre.get("cutoff_hz"), scores,
                               "cross-validated relative error" if relative else "cross-validated RMSE [N·m]")))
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

    rows = parameter_rows(ctx.model.identified.standard, ctx.truth)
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
        _parameter_figure(ctx, rows, flagged),
        "<h3>Standard parameters</h3><div class='scroll'>" + table(
            ["parameter", "nominal", "identified", "true (sim)", "lower", "upper", "std", "flag"],
            [(r.name, r.nominal, r.value, r.true, r.lower, r.upper, r.std, f"at {r.at_bound} bound" if r.at_bound
              else "") for r in rows], row_classes=["flag" if r.at_bound else "" for r in rows]) + "</div>",
    ]
    brows = base_rows(ctx.model.identified.base, ctx.truth)
    pparts.append(ReportFigure("fig-base-parameters", "Base parameters: uncertainty and error",
                               "Relative standard deviation of each base parameter from σ²(WᵀW)⁻¹, and for simulated "
                               "data the error against the simulated robot's true combination in standard "
                               "deviations.", plot_base_parameters(brows)))
    flags = [", ".join(f for f, on in (("poorly identified (rel. std > 100 %)", b.rel_std_percent > 100),
                                       ("error > 3σ", abs(b.error_sigma) > 3)) if on) for b in brows]
    used = {e.preset for e in ctx.inputs.excitations.values()
            if any(r.role == "train" for r in ctx.inputs.recorded_from(e))}
    ctx.warnings.extend(table_warnings(flagged, brows, bad, used))
    pparts.append("<h3>Base parameters</h3><div class='scroll'>" + table(
        ["base parameter", "combination", "identified", "std", "rel. std [%]", "true (sim)", "error / σ", "flag"],
        [(b.name, b.combination, b.value, b.std, b.rel_std_percent, b.true, b.error_sigma, f)
         for b, f in zip(brows, flags)], row_classes=["flag" if f else "" for f in flags]) + "</div>")
    return [identification, Section("parameters", "Parameters", tuple(pparts))]
