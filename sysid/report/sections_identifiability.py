"""The identifiability section: what the training data decided, and what the prior decided.

Drawn from params.json's ``fit.identifiability`` block (written by the fit from
:mod:`sysid.estimation.identifiability`): a bar figure of the informed share of every base
parameter, the prior-decided directions and the friction separability per joint. A params.json
without the block (an older fit) gives no section.
"""

from __future__ import annotations

import html
import math
from typing import Any

import numpy as np

from sysid.render.fig_common import COLORS, new_figure
from sysid.render.html import ReportFigure, Section, table
from sysid.report.sections import Context

__all__ = ["identifiability_section", "plot_informed_share"]

_TICK_FONT = 6


def plot_informed_share(shares: dict[str, float | None], threshold: float) -> Any:
    """Bars of the informed share of each base parameter (1 − posterior/prior variance), red at or
    below ``threshold``; parameters without a prior (None) drawn as a hatched full bar.

    Args:
        shares: base parameter name -> share in [0, 1], or None (no prior).
        threshold: the informed threshold (dashed line).
    """
    names = list(shares)
    values = np.array([1.0 if v is None else float(v) for v in shares.values()])
    none = np.array([v is None for v in shares.values()])
    fig = new_figure(11, 3.0)
    ax = fig.subplots()
    x = np.arange(len(names))
    colors = [COLORS["measured"] if n else COLORS["bound"] if v <= threshold else COLORS["estimated"]
              for v, n in zip(values, none)]
    bars = ax.bar(x, values, color=colors)
    for bar, n in zip(bars, none):
        if n:
            bar.set_hatch("//")
    ax.axhline(threshold, color=COLORS["bound"], lw=0.7, ls="--")
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("informed share")
    ax.set_title(f"share of each base parameter's prior variance the data remove (dashed: {threshold:g}; red: "
                 "at or below it; grey hatched: no prior, the data alone)", fontsize=9, loc="left")
    ax.set_xticks(x, names, rotation=90, fontsize=_TICK_FONT)
    ax.set_xlim(-1, len(names))
    return fig


def _directions_table(block: dict) -> str:
    rows = [(f"{d['data_to_prior']:.3g}", f"{100 * d['informed_share']:.1f} %",
             ", ".join(f"{c['name']} ({100 * c['share']:.0f} %)" for c in d["dominant"]))
            for d in block["prior_decided"]]
    if not rows:
        return "<p class='ok'>No direction is decided by the prior: the data inform every direction more than it.</p>"
    return ("<h3>Directions the prior decides</h3><p>Eigen-directions of the identifiable parameters (in units "
            "of the prior) whose data information is below the prior's, least informed first, named by the "
            "standard parameters holding the most of each.</p><div class='scroll'>"
            + table(["data / prior information", "data's share", "dominant standard parameters"], rows) + "</div>")


def _friction_table(block: dict) -> str:
    rows = [(f["joint"], ", ".join(f["terms"]), "yes" if f.get("still") else "no", "yes" if f["one_way"] else "no",
             f["collinearity_r2"], "yes" if f["separable"] else "NO", f["reason"]) for f in block["friction"]]
    return ("<h3>Friction separability per joint</h3>"
            + table(["joint", "terms", "still", "one-way", "collinearity R²", "separable", "why not"], rows,
                    row_classes=["" if f["separable"] else "flag" for f in block["friction"]]))


def identifiability_section(ctx: Context) -> list[Section]:
    """The section, or nothing when params.json has no ``fit.identifiability`` block."""
    p = ctx.inputs.params
    block = (p or {}).get("fit", {}).get("identifiability")
    if not block:
        return []
    threshold = float(block["informed_threshold"])
    weight = (f"no prior in the fit: measured against a reference prior of weight {block['prior_weight']:g}"
              if block["reference_prior"] else f"the fit's prior weight {block['prior_weight']:g}")
    bad = [f["joint"] for f in block["friction"] if not f["separable"]]
    intro = (f"<p>Before the solve, from the training data's normal equations and {html.escape(weight)}: "
             f"<b>{block['n_informed']} of {block['n_with_prior']}</b> base parameters with a prior are informed "
             f"by the data (more than {100 * threshold:g} % of their prior variance removed), "
             f"{len(block['no_prior'])} have no prior, <b>{len(block['prior_decided'])}</b> directions are decided "
             f"by the prior, and the friction of {len(bad)} joint(s) cannot be separated"
             + (f" ({html.escape(', '.join(bad))})" if bad else "") + ". <code>sysid fit --check-only</code> "
             "prints the same check without fitting.</p>")
    if bad or block["prior_decided"]:
        ctx.warnings.append(f"identifiability: {len(block['prior_decided'])} direction(s) decided by the prior, "
                            f"friction not separable on {len(bad)} joint(s); see the Identifiability section")
    shares = block["informed_share"]
    figure = (ReportFigure("fig-identifiability", "Informed share per base parameter",
                           "1 − posterior/prior variance of each base parameter under the fit's prior: 1, the "
                           "data decide it; 0, the prior does. Grey hatched: no prior (the data alone set it).",
                           plot_informed_share(shares, threshold)) if shares else
              ctx.omitted("fig-identifiability", "no base parameter to draw"))
    weakest = sorted(((s, n) for n, s in shares.items() if s is not None and math.isfinite(s) and s <= threshold))
    parts: list[str | ReportFigure] = [intro, figure]
    if weakest:
        parts.append("<h3>Base parameters the data inform least</h3>"
                     + table(["base parameter", "informed share"], [(n, s) for s, n in weakest[:20]]))
    parts += [_directions_table(block), _friction_table(block)]
    return [Section("identifiability", "Identifiability", tuple(parts))]
