"""The evidence for the fit's preprocessing: where the motion and the torque noise lie, and what
cross-validation scored (the cut-off is chosen from the data, and the report shows why).

Left: the amplitude spectra of a training recording — each joint's position [deg] and its
measured torque [N·m], the largest over joints at each frequency — on log axes. The excitation
is the band where the position spectrum stands above its floor; above the torque spectrum's
knee the measured torque is noise. The chosen cut-off is the solid line, the other candidates
dotted. Right: the cross-validated RMSE of each cut-off candidate (its best prior), the
chosen one marked — the same numbers as ``fit.selection.scores_rmse_Nm`` in params.json.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from typing import Any

import numpy as np

from sysid.render.fig_common import COLORS, new_figure, panel_label
from sysid.report.fig_excitation import amplitude_spectrum

__all__ = ["cutoff_scores", "plot_preprocessing"]

_KEY = re.compile(r"^\s*([0-9.eE+-]+) Hz")


def cutoff_scores(scores: Mapping[str, float | None]) -> dict[float, float]:
    """Cut-off [Hz] → its best cross-validated RMSE [N·m] over the priors, from the selection's table.

    Args:
        scores: ``"12 Hz, prior 0.001" → RMSE`` (params.json ``fit.selection.scores_rmse_Nm``);
            keys without a cut-off (a fixed cut-off, only priors compared) are ignored.
    """
    best: dict[float, float] = {}
    for key, value in scores.items():
        match = _KEY.match(key)
        if match is None or value is None or not np.isfinite(value):
            continue
        cutoff = float(match.group(1))
        best[cutoff] = min(best.get(cutoff, np.inf), float(value))
    return dict(sorted(best.items()))


def plot_preprocessing(t: np.ndarray, q: np.ndarray, tau: np.ndarray, chosen_hz: float | None,
                       scores: Mapping[str, float | None] | None = None,
                       score_label: str = "cross-validated RMSE [N·m]") -> Any:
    """Spectra of a training recording with the cut-offs, and the cut-offs' cross-validated RMSE.

    Args:
        t: (M,) uniformly spaced times [s]; q: (M, n) joint positions [rad]; tau: (M, n)
            measured joint torque [N·m].
        chosen_hz: the fit's cut-off [Hz] (None: not known).
        scores: ``fit.selection.scores_rmse_Nm`` (or ``scores_relative``) or None (then one panel).
        score_label: the scores' axis label.

    Returns:
        A Figure: spectra (left) and, with scores over several cut-offs, RMSE against cut-off (right).
    """
    by_cutoff = cutoff_scores(scores or {})
    fig = new_figure(11 if len(by_cutoff) > 1 else 6.5, 3.4)
    axes = fig.subplots(1, 2 if len(by_cutoff) > 1 else 1, squeeze=False)[0]
    freq, amp_q = amplitude_spectrum(t, np.degrees(np.asarray(q, dtype=float)))
    _, amp_tau = amplitude_spectrum(t, np.asarray(tau, dtype=float))
    keep = freq > 0
    ax = axes[0]
    ax.loglog(freq[keep], amp_q[keep].max(axis=1), color=COLORS["reference"], lw=0.8, label="position [deg]")
    ax.loglog(freq[keep], amp_tau[keep].max(axis=1), color=COLORS["measured"], lw=0.8, label="measured torque [N·m]")
    for cutoff in by_cutoff:
        if cutoff != chosen_hz:
            ax.axvline(cutoff, color=COLORS["bound"], lw=0.6, ls=":")
    if chosen_hz is not None:
        ax.axvline(chosen_hz, color=COLORS["bound"], lw=1.2, label=f"cut-off {chosen_hz:g} Hz")
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("amplitude (largest over joints)")
    ax.legend(fontsize=7, loc="lower left")
    panel_label(ax, "a")
    if len(by_cutoff) > 1:
        ax = axes[1]
        cutoffs = np.array(list(by_cutoff))
        values = np.array(list(by_cutoff.values()))
        ax.semilogx(cutoffs, values, "o-", color=COLORS["estimated"], ms=4, lw=1.0)
        if chosen_hz is not None and chosen_hz in by_cutoff:
            ax.semilogx([chosen_hz], [by_cutoff[chosen_hz]], "o", color=COLORS["bound"], ms=7, label="chosen")
            ax.legend(fontsize=7)
        ax.set_xticks(cutoffs)
        ax.set_xticklabels([f"{c:g}" for c in cutoffs])
        ax.minorticks_off()
        ax.set_xlabel("cut-off [Hz]")
        ax.set_ylabel(score_label)
        panel_label(ax, "b")
    return fig
