"""``sysid report DIR -o report.html``: the whole review of a run in one self-contained file.

:func:`build_report` reads the folder (:func:`sysid.report.inputs.collect_run`) and builds
the sections with their figures; :func:`write_report` renders them (Agg canvas, PNG embedded
as base64) into one HTML file, and optionally the same figures into a PDF
(:func:`write_pdf`), each written to a temporary file and renamed.

The PDF is matplotlib's PdfPages, no other dependency: page 1 is a text summary (title, key
figures, the list of figures, warnings), then one page per figure in the HTML's order with its
number, title and caption. Tables stay in the HTML (a PDF of a 72-row parameter table helps
nobody); the PDF is for printing and archiving the figures.
"""

from __future__ import annotations

import textwrap
from dataclasses import dataclass, field, replace
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from sysid.errors import OutputPathError
from sysid.render.html import ReportFigure, Section, page
from sysid.report.inputs import RunInputs, collect_run
from sysid.report.sections import (FIGURE_IDS, Context, excitation_section, provenance_section, summary_section,
                                   warnings_summary)
from sysid.report.sections_collision import collision_section
from sysid.report.sections_fit import identification_sections
from sysid.report.sections_identifiability import identifiability_section
from sysid.report.sections_runtime import observer_section, scenario_sections

__all__ = ["FIGURE_IDS", "Report", "ReportWritten", "build_report", "write_pdf", "write_report"]


@dataclass(frozen=True, eq=False)
class Report:
    """A built report, not yet rendered.

    Attributes:
        title, subtitle: the page heading.
        sections: content in order.
        inputs: what the folder held.
        warnings: missing pieces and unreadable files.
        rmse: per recording the fit compared (train, validation) its torque RMSE [N·m] as the
            report shows it: ``{"file", "role", "rmse_total", "rmse_per_joint": {joint: value}}``.
        omitted: figure id → why it was left out (it had nothing to show).
    """

    title: str
    subtitle: str
    sections: tuple[Section, ...]
    inputs: RunInputs
    warnings: tuple[str, ...] = field(default=())
    rmse: tuple[dict[str, Any], ...] = field(default=())
    omitted: dict[str, str] = field(default_factory=dict)

    @property
    def figures(self) -> tuple[ReportFigure, ...]:
        """Every figure, in page order."""
        return tuple(p for s in self.sections for p in s.parts if isinstance(p, ReportFigure))

    @property
    def figure_ids(self) -> tuple[str, ...]:
        """The figures' HTML ids, in page order."""
        return tuple(f.id for f in self.figures)


@dataclass(frozen=True)
class ReportWritten:
    """What :func:`write_report` wrote: paths, figure ids and warnings."""

    html: Path
    pdf: Path | None
    figure_ids: tuple[str, ...]
    warnings: tuple[str, ...]
    rmse: tuple[dict[str, Any], ...] = ()
    omitted: dict[str, str] = field(default_factory=dict)

    def summary(self) -> dict:
        """What ``sysid report --json`` prints (``rmse``: the torque RMSE of each compared recording)."""
        return {"output": str(self.html), "pdf": None if self.pdf is None else str(self.pdf),
                "figures": list(self.figure_ids), "n_figures": len(self.figure_ids),
                "missing_figures": [f for f in FIGURE_IDS if f not in self.figure_ids],
                "omitted_figures": dict(self.omitted), "rmse": [dict(r) for r in self.rmse],
                "warnings": list(self.warnings)}


def build_report(folder: str | Path) -> Report:
    """Read a run folder and build every section it has data for.

    Raises:
        InputError: not a folder, or nothing sysid wrote in it.
    """
    inputs = collect_run(folder)
    ctx = Context(inputs)
    generated = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    sections = [summary_section(ctx), excitation_section(ctx), collision_section(ctx), *identification_sections(ctx),
                *identifiability_section(ctx), observer_section(ctx), *scenario_sections(ctx), provenance_section(ctx, generated)]
    # the warnings at the top, once every section has added its own
    sections[0] = replace(sections[0], parts=(warnings_summary(ctx), *sections[0].parts))
    robot = (inputs.params or {}).get("robot") or next((r.spec.get("robot") for r in inputs.scenarios.values()), "run")
    stages = ["excitation", "identification (eq. 7)"]
    if inputs.replays or inputs.scenarios:
        stages.append("momentum observer (eq. 11-16)")
    if inputs.scenarios:
        stages.append("variable admittance (eq. 17-22)")
    subtitle = (f"{Path(folder).resolve().name}/ — {', '.join(stages[:-1])} and {stages[-1]}; generated {generated}")
    rmse = tuple({"file": c.label, "role": c.role, "rmse_total": c.rmse_total,
                  "rmse_per_joint": dict(zip(c.joints, map(float, c.rmse)))} for c in ctx.comparisons)
    return Report(f"sysid identification report: {robot}", subtitle, tuple(sections), inputs, tuple(ctx.warnings),
                  rmse, dict(ctx.omitted_figures))


def _check_output(output: Path, suffix: str, flag: str) -> None:
    if output.suffix.lower() != suffix:
        raise OutputPathError(f"{flag} {output}: expected a {suffix} file name, e.g. report{suffix}")
    if not output.parent.is_dir():
        raise OutputPathError(f"{flag} {output}: folder {output.parent} does not exist; create it first")


def write_report(folder: str | Path, output: str | Path, pdf: str | Path | None = None, dpi: int = 100) -> ReportWritten:
    """Build the report of a folder and write it as one HTML file (and a PDF of the same figures).

    Args:
        folder: the run folder.
        output: the ``.html`` file (written atomically).
        pdf: a ``.pdf`` file for the figures, or None.
        dpi: PNG resolution of the embedded figures.

    Raises:
        OutputPathError: bad output names (nothing is written).
        InputError: a folder without sysid outputs (nothing is written).
    """
    from sysid.atomic import atomic_write_text
    from sysid.render.fig_common import figure_png

    output = Path(output)
    _check_output(output, ".html", "-o")
    if pdf is not None:
        pdf = Path(pdf)
        _check_output(pdf, ".pdf", "--pdf")
    report = build_report(folder)
    text = page(report.title, report.subtitle, report.sections, lambda fig: figure_png(fig, dpi))
    if pdf is not None:
        write_pdf(report, pdf)
    atomic_write_text(output, text)
    return ReportWritten(output, pdf, report.figure_ids, report.warnings, report.rmse, report.omitted)


def _summary_page(report: Report) -> Any:
    """Page 1 of the PDF: title, key figures, the list of figures, warnings (A4, monospace)."""
    from sysid.render.fig_common import new_figure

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


def write_pdf(report: Report, path: str | Path) -> Path:
    """Write the summary page and every figure of a :class:`Report` (atomically).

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
