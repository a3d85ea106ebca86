"""Interaction figures in the manner of the EveR6 paper: range switching (Fig. 9) and the
handshake (Fig. 11, 12, 14, 15, 16).

Every function takes :class:`sysid.report.scenario_runs.ScenarioRun` objects (from
``scenario_run_from_result`` in a notebook, or ``load_scenario_run`` from files). Angles are
drawn in degrees, torques in N·m, time in seconds from the start of the run.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from sysid.render.fig_common import COLORS, TAU_HAT, new_figure

#: A loaded scenario run (:class:`sysid.report.scenario_runs.ScenarioRun`, the report's record of a
#: run folder's log); typed loosely here, below the report layer.
ScenarioRun = Any

__all__ = ["plot_alpha", "plot_handshake", "plot_handshake_phase", "plot_phase_change"]


def _deg(x: np.ndarray) -> np.ndarray:
    return np.degrees(x)


def plot_alpha(off: ScenarioRun, on: ScenarioRun) -> Any:
    """Fig. 9: joint-4 angle moved by the operator, without and with α (eq. 20).

    Top row: the measured angle and the admittance's command θ_m with the bounds θ_u, θ_l;
    bottom row: τ̂_ext against the operator's torque, and α on the right axis.
    """
    fig = new_figure(11, 5.4)
    axes = fig.subplots(2, 2, sharex=True)
    for col, (run, title) in enumerate(((off, "(a) without α"), (on, "(b) with α"))):
        joint = run.admitted[0]
        c, a = run.column(joint), run.admitted.index(joint)
        ax = axes[0, col]
        ax.plot(run.t, _deg(run.q[:, c]), color=COLORS["estimated"], lw=1.0, label=f"{joint} measured")
        ax.plot(run.t, _deg(run.q_cmd[:, c]), color=COLORS["command"], lw=0.8, ls=":", label="command $\\theta_m$")
        upper, lower = run.metrics.get("theta_u_deg"), run.metrics.get("theta_l_deg")
        for value, name in ((upper, r"$\theta_u$"), (lower, r"$\theta_l$")):
            if value is not None:
                ax.axhline(value, color=COLORS["bound"], ls="--", lw=0.9)
                ax.text(run.t[-1], value, f" {name} = {value:g}°", color=COLORS["bound"], va="center", fontsize=8)
        over = (run.metrics.get("overshoot_upper_deg", 0.0), run.metrics.get("overshoot_lower_deg", 0.0))
        ax.set_title(f"{title}: overshoot above $\\theta_u$ {over[0]:.1f}°, below $\\theta_l$ {over[1]:.1f}°", fontsize=9)
        ax.set_ylabel("angle [deg]")
        ax.legend(fontsize=7, loc="lower left")
        ax = axes[1, col]
        ax.plot(run.t, run.tau_ext_est[:, c], color=COLORS["estimated"], lw=0.9, label="$\\hat{\\tau}_{ext}$")
        ax.plot(run.t, run.tau_ext_true[:, c], color=COLORS["truth"], lw=0.8, ls="--", label="$\\tau_{ext}$ (operator)")
        ax.set_ylabel("torque [N·m]")
        ax.set_xlabel("t [s]")
        if run.alpha is not None and np.ptp(run.alpha[:, a]) > 1e-9:
            twin = ax.twinx()
            twin.plot(run.t, run.alpha[:, a], color=COLORS["reference"], lw=0.8, label="α")
            twin.set_ylabel("α", color=COLORS["reference"])
        ax.legend(fontsize=7, loc="lower left")
    return fig


def _window(run: ScenarioRun, t0: float | None, t1: float | None) -> np.ndarray:
    lo = run.t[0] if t0 is None else t0
    hi = run.t[-1] if t1 is None else t1
    return (run.t >= lo) & (run.t <= hi)


def plot_handshake(run: ScenarioRun, t0: float | None = None, t1: float | None = None, title: str = "") -> Any:
    """Fig. 11 / 14 / 15: (a) estimated external torques, (b) reference angles and joint trajectories.

    Args:
        run: a handshake run.
        t0, t1: time window [s] (None: the whole run); Fig. 11 is the steady handshake before
            the pose change, Fig. 14-15 the whole run with it.
        title: figure title.

    The pose change (the person lowering the hand) is marked by a vertical line when it falls in
    the window; the bottom panels show θ_d (eq. 22's variable reference), the command θ_m and
    the measured angle.
    """
    mask = _window(run, t0, t1)
    t = run.t[mask]
    change = run.metrics.get("pose_change_s")
    fig = new_figure(11, 5.4)
    axes = fig.subplots(2, len(run.admitted), sharex=True, squeeze=False)
    for k, joint in enumerate(run.admitted):
        c = run.column(joint)
        ax = axes[0, k]
        ax.plot(t, run.tau_ext_est[mask, c], color=COLORS["estimated"], lw=0.9, label="$\\hat{\\tau}_{ext}$ (observer)")
        ax.plot(t, run.tau_ext_true[mask, c], color=COLORS["truth"], lw=0.7, ls="--", label="$\\tau_{ext}$ (person)")
        ax.set_title(f"(a) external torque, {joint}", fontsize=9, loc="left")
        ax.set_ylabel("torque [N·m]")
        ax = axes[1, k]
        ax.plot(t, _deg(run.q[mask, c]), color=COLORS["estimated"], lw=1.0, label="measured θ")
        ax.plot(t, _deg(run.q_cmd[mask, c]), color=COLORS["command"], lw=0.8, ls=":", label="command $\\theta_m$")
        if run.theta_d is not None:
            ax.plot(t, _deg(run.theta_d[mask, k]), color=COLORS["reference"], lw=1.3, label="reference $\\theta_d$")
        ax.set_title(f"(b) joint trajectory, {joint}", fontsize=9, loc="left")
        ax.set_ylabel("angle [deg]")
        ax.set_xlabel("t [s]")
        for row in axes[:, k]:
            if change is not None and t[0] < change < t[-1]:
                row.axvline(change, color="0.4", lw=0.8, ls="-.")
    axes[0, 0].legend(fontsize=7, loc="upper right")
    axes[1, 0].legend(fontsize=7, loc="upper right")
    after = run.metrics.get("mean_abs_tau_ext_after_pose_change")
    text = title or f"handshake, {run.spec.get('reference', '?')} reference"
    if after is not None and (t1 is None or (change is not None and t1 > change)):
        text += f": mean |{TAU_HAT}| after the pose change {after:.3f} N·m"
    fig.suptitle(text, fontsize=10)
    return fig


def plot_handshake_phase(run: ScenarioRun, t0: float | None = None, t1: float | None = None, title: str = "") -> Any:
    """Fig. 12: phase plots (θ against θ̇) of the admitted joints over a time window."""
    mask = _window(run, t0, t1)
    fig = new_figure(11, 4.2)
    axes = fig.subplots(1, len(run.admitted), squeeze=False)[0]
    for k, (ax, joint) in enumerate(zip(axes, run.admitted)):
        c = run.column(joint)
        ax.plot(_deg(run.q[mask, c]), _deg(run.dq[mask, c]), color=COLORS["estimated"], lw=0.7)
        ax.set_xlabel("θ [deg]")
        ax.set_ylabel("$\\dot{\\theta}$ [deg/s]")
        ax.set_title(f"({'ab'[k % 2]}) phase plot of {joint}", fontsize=9, loc="left")
    fig.suptitle(title or "handshake phase plots", fontsize=10)
    return fig


def plot_phase_change(runs: Sequence[ScenarioRun], settle_s: float = 2.0) -> Any:
    """Fig. 16: phase plots before (a, c) and after (b, d) the pose change, one row per joint.

    Args:
        runs: handshake runs to overlay (variable reference first, then fixed).
        settle_s: seconds skipped after the start and after the pose change (transients).
    """
    base = runs[0]
    change = float(base.metrics.get("pose_change_s", base.t[-1] / 2))
    fig = new_figure(11, 3.2 * len(base.admitted) + 0.4)
    axes = fig.subplots(len(base.admitted), 2, squeeze=False)
    letters = iter("abcdefgh")
    for k, joint in enumerate(base.admitted):
        for col, (lo, hi, when) in enumerate(((settle_s, change, "before"), (change + settle_s, None, "after"))):
            ax = axes[k, col]
            for j, run in enumerate(runs):
                mask = _window(run, lo, hi)
                c = run.column(joint)
                ax.plot(_deg(run.q[mask, c]), _deg(run.dq[mask, c]), lw=0.7 if j == 0 else 0.6,
                        color=COLORS["estimated"] if j == 0 else COLORS["alt"], alpha=1.0 if j == 0 else 0.7,
                        label=f"{run.spec.get('reference', '?')} reference")
            ax.set_title(f"({next(letters)}) {joint}, {when} the pose change", fontsize=9, loc="left")
            ax.set_xlabel("θ [deg]")
            ax.set_ylabel("$\\dot{\\theta}$ [deg/s]")
    axes[0, 0].legend(fontsize=7, loc="upper right")
    return fig
