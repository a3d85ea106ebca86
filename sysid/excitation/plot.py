"""Figure of an excitation trajectory: position, velocity and acceleration of every joint.

matplotlib is imported inside :func:`plot_trajectory` only, with the non-interactive Agg
backend, so importing sysid never needs a display.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from sysid.errors import OutputPathError
from sysid.excitation.design import ExcitationResult
from sysid.atomic import atomic_write

__all__ = ["plot_trajectory", "save_plot"]

_ROWS = (("q", "position [deg]", "lower", "upper"), ("dq", "velocity [deg/s]", "velocity", None),
         ("ddq", "acceleration [deg/s²]", "acceleration", None))


def plot_trajectory(result: ExcitationResult) -> Any:
    """A matplotlib Figure: one row per joint, columns position, velocity, acceleration (degrees).

    Limits are dashed red lines; the start and end windows are shaded grey.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    traj, timing = result.trajectory, result.timing
    n = traj.n_joints
    fig = Figure(figsize=(12, 1.9 * n + 1.0), constrained_layout=True)
    axes = np.atleast_2d(fig.subplots(n, 3, sharex=True, squeeze=False))
    for i, joint in enumerate(traj.joints):
        lim = result.limits.limits[joint]
        for col, (key, label, lo_key, hi_key) in enumerate(_ROWS):
            ax = axes[i, col]
            ax.plot(traj.t, np.degrees(getattr(traj, key)[:, i]), lw=1.0)
            if hi_key is not None:
                bounds = (lim[lo_key], lim[hi_key])
            else:
                bounds = (-lim[lo_key], lim[lo_key])
            for bound in bounds:
                if math.isfinite(bound):
                    ax.axhline(math.degrees(bound), color="tab:red", ls="--", lw=0.8)
            ax.axvspan(0.0, timing.series_offset, color="0.9", zorder=0)
            ax.axvspan(timing.series_end, timing.duration, color="0.9", zorder=0)
            if i == 0:
                ax.set_title(label)
            if col == 0:
                ax.set_ylabel(joint)
            if i == n - 1:
                ax.set_xlabel("t [s]")
    fig.suptitle(f"{result.robot} — preset {result.preset}, κ = {result.quality.condition_number:.4g}")
    return fig


def save_plot(result: ExcitationResult, path: str | Path) -> Path:
    """Draw :func:`plot_trajectory` into a PNG file (temporary file, then rename).

    Raises:
        OutputPathError: the path does not end in ``.png`` or its folder does not exist.
    """
    path = Path(path)
    if path.suffix.lower() != ".png":
        raise OutputPathError(f"--plot {path}: expected a .png path, e.g. --plot traj.png")
    if not path.parent.is_dir():
        raise OutputPathError(f"--plot {path}: folder {path.parent} does not exist; create it first")
    fig = plot_trajectory(result)
    with atomic_write(path, "wb") as handle:
        fig.savefig(handle, dpi=100, format="png")
    return path
