"""Reach figure (seed 001's task): distance to the target and lag behind the plan, one colour per
gravity compensation (none, nominal, identified)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from sysid.report.fig_common import new_figure

__all__ = ["plot_reach"]


def plot_reach(results: Mapping[str, Any]) -> Any:
    """(a) distance of the tool to the target [mm] over time (log axis, settling band dashed);
    (b) distance of the tool from the planned path at the same instant [mm]: the lag while moving.

    Args:
        results: label → :class:`sysid.runtime.ReachResult` (same target), e.g.
            ``{"no compensation": ..., "nominal": ..., "identified": ...}``.
    """
    fig = new_figure(11, 4.2)
    ax_err, ax_path = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.4, 1.0]})
    first = next(iter(results.values()))
    for k, (label, res) in enumerate(results.items()):
        color = f"C{k}"
        settle = "not settled" if res.settling_time_s is None else f"settles {res.settling_time_s:.2f} s"
        ax_err.semilogy(res.t, np.maximum(1e3 * res.error, 1e-3), color=color, lw=1.1,
                        label=f"{label}: final {1e3 * res.final_error_m:.2f} mm, {settle}")
        m = min(len(res.plan.t), len(res.t))
        lag = np.linalg.norm(res.tool[:m] - res.plan.p_ref[:m], axis=1)
        ax_path.plot(res.t[:m], 1e3 * lag, color=color, lw=1.1, label=f"{label}: peak {1e3 * lag.max():.1f} mm")
    ax_err.axhline(1e3 * first.spec.settle_tolerance_m, color="0.4", ls="--", lw=0.8)
    ax_err.axvline(first.spec.tmove_s, color="0.6", ls=":", lw=0.8)
    ax_err.set_xlabel("t [s]")
    ax_err.set_ylabel("distance to target [mm]")
    ax_err.set_title("(a) tool error (dashed: settling band; dotted: end of the planned move)", fontsize=9, loc="left")
    ax_err.legend(fontsize=7, loc="upper right")
    ax_path.axvline(first.spec.tmove_s, color="0.6", ls=":", lw=0.8)
    ax_path.set_xlabel("t [s]")
    ax_path.set_ylabel("distance from the plan [mm]")
    ax_path.set_title(f"(b) tool behind its planned path, {first.spec.arm} arm", fontsize=9, loc="left")
    ax_path.legend(fontsize=7, loc="upper right")
    return fig
