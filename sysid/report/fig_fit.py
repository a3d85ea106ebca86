"""Identification figures: measured against estimated torque (the paper's Fig. 2), residuals,
RMSE against the noise floor, and where the parameters landed."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from sysid.report.analysis import BaseRow, ParameterRow, TorqueComparison
from sysid.render.fig_common import COLORS, new_figure

__all__ = ["NEAR_ZERO_NOMINAL", "ParameterGroups", "parameter_groups", "plot_base_parameters", "plot_parameters",
           "plot_residuals", "plot_rmse_noise", "plot_torque_fit"]


def _grid(fig: Any, n: int, cols: int, **kw: Any) -> list[Any]:
    rows = math.ceil(n / cols)
    axes = fig.subplots(rows, cols, squeeze=False, **kw).ravel()
    for ax in axes[n:]:
        ax.set_visible(False)
    return list(axes[:n])


def plot_torque_fit(comparison: TorqueComparison, cols: int = 2) -> Any:
    """Measured torque N·K·I (grey) and the identified model's torque (blue), one panel per joint.

    Each panel's title gives the joint's RMSE [N·m] and, for simulated data, the noise floor
    N·K·σ_I it should approach.
    """
    n = len(comparison.joints)
    fig = new_figure(11, 1.9 * math.ceil(n / cols) + 0.6)
    axes = _grid(fig, n, cols, sharex=True)
    rmse = comparison.rmse
    for i, (ax, joint) in enumerate(zip(axes, comparison.joints)):
        ax.plot(comparison.t, comparison.measured[:, i], color=COLORS["measured"], lw=1.3, label="measured N·K·I")
        ax.plot(comparison.t, comparison.estimated[:, i], color=COLORS["estimated"], lw=0.8, label="estimated")
        floor = "" if comparison.noise_floor is None else f", noise floor {comparison.noise_floor[i]:.3f}"
        ax.set_title(f"{joint}: RMSE {rmse[i]:.3f} N·m{floor}", fontsize=9)
        ax.set_ylabel("torque [N·m]")
    for ax in axes[-cols:]:
        ax.set_xlabel("t [s]")
    axes[0].legend(fontsize=7, loc="upper right")
    fig.suptitle(f"{comparison.label} ({comparison.role}): total RMSE {comparison.rmse_total:.4f} N·m", fontsize=10)
    return fig


def plot_residuals(comparisons: Sequence[TorqueComparison], cols: int = 3, bins: int = 60) -> Any:
    """Histograms of measured − estimated torque per joint, one colour per recording.

    The black curve is the normal density of the noise floor N(0, (N·K·σ_I)²): a residual no
    wider than it is measurement noise, wider or shifted is model error.
    """
    joints = comparisons[0].joints
    n = len(joints)
    fig = new_figure(11, 2.0 * math.ceil(n / cols) + 0.4)
    axes = _grid(fig, n, cols)
    for i, (ax, joint) in enumerate(zip(axes, joints)):
        spread = max(float(np.percentile(np.abs(c.residual[:, i]), 99.5)) for c in comparisons)
        edges = np.linspace(-1.2 * spread, 1.2 * spread, bins + 1)
        for k, comp in enumerate(comparisons):
            r = comp.residual[:, i]
            ax.hist(r, bins=edges, density=True, histtype="step", lw=1.2, color=COLORS.get(comp.role, f"C{k}"),
                    label=f"{comp.role}: mean {r.mean():+.3f}, std {r.std():.3f}")
        floor = comparisons[0].noise_floor
        if floor is not None:
            x = np.linspace(edges[0], edges[-1], 200)
            s = floor[i]
            ax.plot(x, np.exp(-0.5 * (x / s) ** 2) / (s * math.sqrt(2 * math.pi)), color=COLORS["truth"], lw=0.9,
                    label=f"noise floor σ = {s:.3f}")
        ax.set_title(joint, fontsize=9)
        ax.set_xlabel("residual [N·m]")
        ax.legend(fontsize=6, loc="upper left")
    return fig


def plot_rmse_noise(comparisons: Sequence[TorqueComparison]) -> Any:
    """Per-joint RMSE of each recording beside the noise floor (black bars): RMSE/floor ≈ 1 means
    the model explains everything but the current noise."""
    joints = comparisons[0].joints
    x = np.arange(len(joints))
    groups = len(comparisons) + 1
    width = 0.8 / groups
    fig = new_figure(11, 3.0)
    ax = fig.subplots()
    for k, comp in enumerate(comparisons):
        ax.bar(x + (k - groups / 2 + 0.5) * width, comp.rmse, width, color=COLORS.get(comp.role, f"C{k}"),
               label=f"{comp.role} ({comp.label}): total {comp.rmse_total:.4f}")
    floor = comparisons[0].noise_floor
    if floor is not None:
        ax.bar(x + (groups / 2 - 0.5) * width, floor, width, color="0.2", label="noise floor N·K·$\\sigma_I$")
        for k, comp in enumerate(comparisons):
            for i in range(len(joints)):
                ax.annotate(f"{comp.rmse[i] / floor[i]:.2f}×", (x[i] + (k - groups / 2 + 0.5) * width, comp.rmse[i]),
                            ha="center", va="bottom", fontsize=6)
    ax.set_xticks(x, joints)
    ax.set_ylabel("torque RMSE [N·m]")
    ax.legend(fontsize=7, loc="lower center", ncol=groups, bbox_to_anchor=(0.5, 1.0))
    ax.margins(y=0.12)
    return fig


#: A nominal below this magnitude (SI) has no ratio worth drawing: value/nominal would blow up
#: (1e18 on a nominal of 1e-18); such parameters are left out of panel (b) and counted.
NEAR_ZERO_NOMINAL = 1e-6


@dataclass(frozen=True)
class ParameterGroups:
    """What :func:`plot_parameters` draws of the standard parameters, and what it leaves out.

    Attributes:
        boxed: parameters between two finite bounds (drawn in their bounds).
        one_sided: parameters with one finite bound and a nominal to compare with (value/nominal).
        left_out: one line per kind of parameter not drawn, and why.
    """

    boxed: tuple[ParameterRow, ...]
    one_sided: tuple[ParameterRow, ...]
    left_out: tuple[str, ...]


def parameter_groups(rows: Sequence[ParameterRow]) -> ParameterGroups:
    """Sort the standard parameters into the panels of :func:`plot_parameters`."""
    boxed = [r for r in rows if math.isfinite(r.upper - r.lower) and r.upper > r.lower]
    one = [r for r in rows if math.isfinite(r.lower) != math.isfinite(r.upper)]
    unbounded = [r for r in rows if not math.isfinite(r.lower) and not math.isfinite(r.upper)]
    near_zero = [r for r in one if abs(r.nominal) < NEAR_ZERO_NOMINAL]
    notes = []
    if unbounded:
        notes.append(f"{len(unbounded)} parameter(s) without bounds (the fit's --bounds none): no position in "
                     "bounds to draw; the table gives their values")
    if near_zero:
        notes.append(f"{len(near_zero)} one-sided parameter(s) with a zero nominal: no value/nominal to draw")
    return ParameterGroups(tuple(boxed), tuple(r for r in one if r not in near_zero), tuple(notes))


def plot_parameters(rows: Sequence[ParameterRow]) -> Any | None:
    """Where the standard parameters landed (None when no parameter has anything to draw).

    (a) Parameters with two finite bounds, placed in their bounds (0 = lower, 1 = upper);
    (b) parameters with a one-sided bound (friction, armature), as value/nominal with ±2σ
    bars. Dots: identified (red when at a bound); grey: nominal; crosses: the simulated robot's
    true value when known (outside the frame: clipped to it). What is left out, and why, is
    :func:`parameter_groups`' ``left_out``; a panel with nothing to show is not drawn.
    """
    groups = parameter_groups(rows)
    boxed, open_ = list(groups.boxed), list(groups.one_sided)
    if not boxed and not open_:
        return None
    # at most PER_ROW names per panel row, so the tick labels stay readable (72 names at 5 px
    # were not): long lists are split into stacked rows, friction gets a row of its own
    chunks = [boxed[i:i + PER_ROW] for i in range(0, len(boxed), PER_ROW)]
    n_rows = len(chunks) + int(bool(open_))
    fig = new_figure(11, 2.6 * n_rows + 0.4)
    axes = fig.subplots(n_rows, 1, squeeze=False)[:, 0]
    for k, (ax, chunk) in enumerate(zip(axes, chunks)):
        _boxed_panel(ax, chunk, first=k == 0, part=f" ({k + 1}/{len(chunks)})" if len(chunks) > 1 else "")
    if open_:
        bx = axes[-1]
        x = np.arange(len(open_))
        nominal = np.array([r.nominal for r in open_])
        ratio = np.array([r.value for r in open_]) / nominal
        err = 2 * np.nan_to_num(np.array([r.std for r in open_]) / np.abs(nominal))
        bx.errorbar(x, ratio, yerr=err, fmt="o", ms=3.5, color=COLORS["estimated"], elinewidth=0.8, capsize=2,
                    label="identified ±2σ")
        truth = np.array([r.true for r in open_]) / nominal
        if np.isfinite(truth).any():
            bx.scatter(x, truth, marker="x", s=16, color=COLORS["truth"], lw=0.8, label="true", zorder=3)
        bx.axhline(1.0, color="0.6", lw=0.8)
        bx.set_xticks(x, [r.name for r in open_], rotation=90, fontsize=TICK_FONT)
        bx.set_xlim(-1, max(len(open_), PER_ROW // 2))
        bx.set_ylabel("value / nominal")
        bx.set_title(f"({'b' if boxed else 'a'}) one-sided bounds (friction, armature)", fontsize=9, loc="left")
        bx.legend(fontsize=7, loc="best")
    return fig


PER_ROW = 24  # parameter names per panel row: 11 in / 24 = 0.46 in per 7 pt label
TICK_FONT = 7


def _boxed_panel(ax: Any, boxed: Sequence[ParameterRow], first: bool, part: str) -> None:
    """Panel (a) of :func:`plot_parameters` for one row of parameters: positions in their bounds."""
    x = np.arange(len(boxed))
    width = np.array([r.upper - r.lower for r in boxed])
    lower = np.array([r.lower for r in boxed])
    pos = np.array([r.position for r in boxed])
    hit = np.array([bool(r.at_bound) for r in boxed], dtype=bool)
    true = (np.array([r.true for r in boxed]) - lower) / width if boxed else np.array([])
    ax.scatter(x, (np.array([r.nominal for r in boxed]) - lower) / width if boxed else x, marker="_", s=60,
               color="0.6", label="nominal", zorder=2)
    if np.isfinite(true).any():
        ax.scatter(x, np.clip(true, -0.05, 1.05), marker="x", s=14, color=COLORS["truth"], lw=0.8,
                   label="true (simulated robot)", zorder=3)
    if len(x):
        ax.scatter(x[~hit], pos[~hit], s=12, color=COLORS["estimated"], label="identified", zorder=4)
    if hit.any():
        ax.scatter(x[hit], pos[hit], s=22, color=COLORS["bound"], label="identified, at a bound", zorder=5)
    for level in (0.0, 1.0):
        ax.axhline(level, color=COLORS["bound"], lw=0.6, ls="--")
    ax.set_ylim(-0.1, 1.1)
    ax.set_xlim(-1, PER_ROW)
    ax.set_xticks(x, [r.name for r in boxed], rotation=90, fontsize=TICK_FONT)
    ax.set_ylabel("position in bounds")
    ax.set_title(f"(a) parameters between two bounds{part}", fontsize=9, loc="left")
    if first:
        ax.legend(fontsize=7, ncol=2, loc="lower left")


def plot_base_parameters(rows: Sequence[BaseRow]) -> Any:
    """(a) relative standard deviation of each base parameter [%] (log axis); (b) when the truth is
    known, the identification error in standard deviations, (β̂ − β)/σ, with the ±2σ band."""
    truth = any(math.isfinite(r.true) for r in rows)
    fig = new_figure(11, 5.2 if truth else 3.0)
    axes = fig.subplots(2 if truth else 1, 1, sharex=True, squeeze=False)[:, 0]
    x = np.arange(len(rows))
    rel = np.array([r.rel_std_percent for r in rows])
    axes[0].bar(x, np.where(np.isfinite(rel), rel, 0.0), color=COLORS["estimated"])
    axes[0].set_yscale("log")
    axes[0].axhline(10.0, color=COLORS["bound"], lw=0.7, ls="--")
    axes[0].set_ylabel("relative std [%]")
    axes[0].set_title("(a) uncertainty $\\sigma/|\\hat{\\beta}|$ (dashed: 10 %)", fontsize=9, loc="left")
    if truth:
        err = np.array([r.error_sigma for r in rows])
        colors = [COLORS["bound"] if abs(e) > 3 else COLORS["estimated"] for e in err]
        axes[1].bar(x, np.where(np.isfinite(err), err, 0.0), color=colors)
        axes[1].axhspan(-2, 2, color="0.9", zorder=0)
        axes[1].set_ylabel("($\\hat{\\beta} - \\beta_{true}$)/σ")
        axes[1].set_title("(b) error against the simulated robot, in standard deviations (grey: ±2σ; red: > 3σ)",
                          fontsize=9, loc="left")
    axes[-1].set_xticks(x, [r.name for r in rows], rotation=90, fontsize=TICK_FONT)
    axes[-1].set_xlim(-1, len(rows))
    return fig
