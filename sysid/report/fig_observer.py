"""Observer figure: the momentum observer's τ̂_ext replayed over a log, against the known torque."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from sysid.report.fig_common import COLORS, new_figure

__all__ = ["plot_observer_replay"]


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
