"""What every report figure shares: how a figure is made, its colours, how it becomes a PNG.

Figures are :class:`matplotlib.figure.Figure` objects made without ``pyplot``: no global
figure registry, no backend chosen at import. A notebook shows them inline (they are the
last expression of a cell after ``%matplotlib inline``); :func:`figure_png` and
:func:`figure_svg` render them with the Agg/SVG canvases explicitly, which is what the
report writer does, so no display is ever needed.
"""

from __future__ import annotations

import io
from typing import Any

__all__ = ["COLORS", "TAU", "TAU_HAT", "figure_png", "figure_svg", "new_figure", "panel_label"]

#: Labels in matplotlib's mathtext: the estimated and the true external torque.
TAU_HAT = r"$\hat{\tau}_{ext}$"
TAU = r"$\tau_{ext}$"

#: Colours by meaning, the same in every figure.
COLORS: dict[str, str] = {
    "measured": "0.55",
    "estimated": "tab:blue",
    "truth": "black",
    "reference": "tab:orange",
    "command": "tab:green",
    "bound": "tab:red",
    "paper": "tab:purple",
    "optimized": "tab:blue",
    "train": "tab:blue",
    "validation": "tab:orange",
    "alt": "tab:green",
}


def new_figure(width: float, height: float) -> Any:
    """A constrained-layout Figure of ``width`` × ``height`` inches, not registered with pyplot."""
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), layout="constrained")


def figure_png(fig: Any, dpi: int = 100) -> bytes:
    """The figure as PNG bytes, drawn by the Agg canvas."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi)
    return buffer.getvalue()


def figure_svg(fig: Any) -> str:
    """The figure as SVG text."""
    from matplotlib.backends.backend_svg import FigureCanvasSVG

    FigureCanvasSVG(fig)
    buffer = io.StringIO()
    fig.savefig(buffer, format="svg")
    return buffer.getvalue()


def panel_label(ax: Any, text: str) -> None:
    """A bold ``(a)``-style label in the top-left corner of an axes, as the paper's panels have."""
    ax.text(0.01, 0.98, text, transform=ax.transAxes, ha="left", va="top", fontweight="bold", fontsize=9,
            bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.7})
