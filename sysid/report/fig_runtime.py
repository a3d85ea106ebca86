"""Runtime figures: the momentum observer's τ̂_ext replayed over a log against the known torque,
and seed 001's reach (distance to the target and lag behind the plan) per gravity compensation."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from sysid.render.fig_common import COLORS, new_figure

__all__ = ["plot_observer_replay", "plot_reach"]


def plot_observer_replay(dataset: Any, cols: int = 2, title: str | None = None) -> Any:
    """τ̂_ext (blue) and, for simulated logs, the injected τ_ext (black dashed), one panel per joint.

    Args:
        dataset: a :class:`sysid.dataset.Dataset` with ``tau_ext_est`` (``sysid replay -o``);
            t (N,) [s], torques (N, n) [N·m].
        cols: panel columns.
        title: figure title (default: the replay's model and gain from the metadata).

    Returns:
        A Figure; each panel's title gives the residual RMS and, with a known torque, the
        tracking RMSE [N·m].
    """
    est = np.asarray(dataset.tau_ext_est)
    true = None if dataset.tau_ext_true is None else np.asarray(dataset.tau_ext_true)
    joints = tuple(dataset.names)
    n = len(joints)
    rows = math.ceil(n / cols)
    fig = new_figure(11, 1.8 * rows + 0.6)
    axes = fig.subplots(rows, cols, sharex=True, squeeze=False).ravel()
    for ax in axes[n:]:
        ax.set_visible(False)
    for i, (ax, joint) in enumerate(zip(axes, joints)):
        ax.plot(dataset.t, est[:, i], color=COLORS["estimated"], lw=0.9, label="$\\hat{\\tau}_{ext}$ (observer)")
        text = f"{joint}: RMS {math.sqrt(float(np.mean(est[:, i] ** 2))):.3f} N·m"
        if true is not None:
            ax.plot(dataset.t, true[:, i], color=COLORS["truth"], lw=0.9, ls="--", label="$\\tau_{ext}$ (injected)")
            text += f", tracking RMSE {math.sqrt(float(np.mean((est[:, i] - true[:, i]) ** 2))):.3f}"
        ax.set_title(text, fontsize=9)
        ax.set_ylabel("[N·m]")
    for ax in axes[max(0, n - cols):n]:
        ax.set_xlabel("t [s]")
    axes[0].legend(fontsize=7, loc="upper right")
    replay = dataset.metadata.get("replay", {})
    fig.suptitle(title or f"observer replay: model {replay.get('model', '?')}, gain L = "
                          f"{replay.get('observer_gain', '?')} 1/s", fontsize=10)
    return fig


def plot_reach(results: Mapping[str, Any]) -> Any:
    """(a) distance of the tool to the target [mm] over time (log axis, settling band dashed);
    (b) distance of the tool from the planned path at the same instant [mm]: the lag while moving.

    Args:
        results: label → :class:`sysid.pipeline.reach_run.ReachResult` (same target), e.g.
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
