"""Building blocks of figures and HTML pages, below every stage that draws: the report, and the
scenarios, whose modules draw their own figures and sections.

* :mod:`~sysid.render.fig_common` — how a figure is made (matplotlib without pyplot, imported
  when a figure is), its colours and labels, PNG/SVG rendering;
* :mod:`~sysid.render.html` — a self-contained HTML page: figures, sections, tables, the table
  of a set of runs' metrics and goals.

Nothing here knows a robot, a log or a stage.
"""

from __future__ import annotations

from sysid.render.fig_common import COLORS, TAU, TAU_HAT, figure_png, figure_svg, new_figure, panel_label
from sysid.render.html import ReportFigure, Section, fmt, metric_table, page, table

__all__ = ["COLORS", "ReportFigure", "Section", "TAU", "TAU_HAT", "figure_png", "figure_svg", "fmt", "metric_table",
           "new_figure", "page", "panel_label", "table"]
