"""The report's figures as a PDF: matplotlib's PdfPages, no other dependency.

Page 1 is a text summary (title, key figures, warnings); then one page per figure, in the
HTML's order, with its number, title and caption. Tables stay in the HTML (a PDF of a
72-row parameter table helps nobody); the PDF is for printing and archiving the figures.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

__all__ = ["write_pdf"]


def _summary_page(report) -> object:
    from sysid.report.fig_common import new_figure

    fig = new_figure(8.27, 11.69)  # A4 portrait
    lines = [report.title, "", *textwrap.wrap(report.subtitle, 95), ""]
    params = report.inputs.params
    if params:
        fit = params["fit"]
        val = (fit.get("validation") or [{}])[0]
        lines += [f"robot {params['robot']}: {len(params['joints'])} identified joints ({', '.join(params['joints'])}), "
                  f"{len(params['base_parameters']['names'])} base parameters",
                  f"condition number {fit['condition_number']:.4g}; solver {fit['solver']['name']}: "
                  f"{fit['solver']['status']}",
                  f"torque RMSE train {fit['train']['rmse_total']:.4f} N·m, validation "
                  f"{val.get('rmse_total', float('nan')):.4f} N·m",
                  f"physically consistent: {'yes' if fit['physically_consistent'] else 'no'}", ""]
    lines.append("Figures:")
    lines += [f"  {k}. {f.title}" for k, f in enumerate(report.figures, 1)]
    warnings = list((params or {}).get("fit", {}).get("warnings", [])) + list(report.warnings)
    if warnings:
        lines += ["", "Warnings:"] + [w for item in warnings for w in textwrap.wrap("- " + item, 100)]
    fig.text(0.06, 0.96, "\n".join(lines[:90]), va="top", ha="left", fontsize=8, family="monospace")
    return fig


def write_pdf(report, path: str | Path) -> Path:
    """Write the summary page and every figure of a :class:`sysid.report.report.Report` (atomically).

    Returns:
        The path written.
    """
    from matplotlib.backends.backend_pdf import FigureCanvasPdf, PdfPages

    from sysid.atomic import atomic_write

    path = Path(path)
    with atomic_write(path, "wb") as handle, PdfPages(handle, metadata={"Title": report.title,
                                                                       "Creator": "sysid report"}) as pdf:
        first = _summary_page(report)
        FigureCanvasPdf(first)
        pdf.savefig(first)
        for k, item in enumerate(report.figures, 1):
            fig = item.figure
            FigureCanvasPdf(fig)
            caption = textwrap.fill(f"Figure {k}. {item.title}. {item.caption}", 150)
            fig.supxlabel(caption, fontsize=7, x=0.01, ha="left")
            pdf.savefig(fig)
    return path
