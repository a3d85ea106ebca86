"""The HTML of the report: one self-contained page (inline CSS, figures as base64 PNG).

Nothing is fetched when the page is opened: no script, no font, no stylesheet link, so it
reads the same offline, in a mail attachment or years later. Each figure is a
``<figure id="fig-...">`` with a numbered ``<figcaption>``, each section an ``<section id=...>``
listed in the table of contents.
"""

from __future__ import annotations

import base64
import html
import math
import numbers
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

__all__ = ["ReportFigure", "Section", "fmt", "goal_text", "metric_table", "page", "table"]


@dataclass(frozen=True, eq=False)
class ReportFigure:
    """A figure of the report.

    Attributes:
        id: HTML id (``fig-torque-validation``); the tests look for these.
        title: short title (the caption's first words).
        caption: what the figure shows and how to read it.
        figure: the matplotlib Figure.
    """

    id: str
    title: str
    caption: str
    figure: Any


@dataclass(frozen=True, eq=False)
class Section:
    """A report section: an id, a title and its parts (HTML strings and figures, in order)."""

    id: str
    title: str
    parts: tuple[str | ReportFigure, ...]


def fmt(value: Any, digits: int = 4) -> str:
    """A number for a table: ``digits`` significant digits, ``–`` for None/NaN, ±∞ spelled out."""
    if value is None:
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, numbers.Integral):
        return str(int(value))
    try:
        x = float(value)
    except (TypeError, ValueError):
        return html.escape(str(value))
    if math.isnan(x):
        return "–"
    if math.isinf(x):
        return "∞" if x > 0 else "−∞"
    return f"{x:.{digits}g}"


def table(header: Sequence[str], rows: Iterable[Sequence[Any]], cls: str = "", raw: bool = False,
          row_classes: Sequence[str] | None = None) -> str:
    """An HTML table; cells are escaped (numbers formatted by :func:`fmt`) unless ``raw``."""
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = []
    for k, row in enumerate(rows):
        cells = "".join(f"<td>{c}</td>" if raw else f"<td class='n'>{fmt(c)}</td>" if not isinstance(c, str)
                        else f"<td>{html.escape(c)}</td>" for c in row)
        rc = row_classes[k] if row_classes is not None and row_classes[k] else ""
        body.append(f"<tr class='{rc}'>{cells}</tr>" if rc else f"<tr>{cells}</tr>")
    return (f"<div class='wide'><table class='{cls}'><thead><tr>{head}</tr></thead>"
            f"<tbody>{''.join(body)}</tbody></table></div>")


_CSS = """
body{font-family:system-ui,-apple-system,'Segoe UI',Roboto,'DejaVu Sans',sans-serif;margin:0;color:#1d1d1f;
background:#fafafa;line-height:1.45}
main{max-width:1180px;margin:0 auto;padding:1.2em 2em 4em;background:#fff}
h1{font-size:1.6em;margin:.4em 0 .1em}h2{font-size:1.3em;border-bottom:2px solid #dde;padding-bottom:.2em;
margin-top:2.2em}h3{font-size:1.05em;margin:1.4em 0 .4em}
.sub{color:#555;margin:0 0 1em}
nav{background:#f3f4f8;border:1px solid #e0e2ea;padding:.6em 1em;margin:1em 0;columns:2;font-size:.92em}
nav a{color:#234;text-decoration:none}nav a:hover{text-decoration:underline}
table{border-collapse:collapse;margin:.5em 0 1em;font-size:.86em}
th,td{border:1px solid #dcdfe6;padding:.25em .55em;text-align:left;vertical-align:top}td.n{text-align:right;
font-variant-numeric:tabular-nums}.wide{max-width:100%;overflow-x:auto}
th{background:#f0f2f7;text-align:center}td:first-child{text-align:left;font-family:ui-monospace,Menlo,Consolas,
'DejaVu Sans Mono',monospace}
table.kv td:first-child{font-family:inherit;font-weight:600;background:#fafbfc}table.kv td{text-align:left}
.scroll{max-height:34em;overflow-y:auto;border:1px solid #e6e8ee;display:inline-block}
.scroll table{margin:0}
tr.flag td{background:#fff1f0}tr.flag td:last-child{color:#b3261e;font-weight:600}
.scroll .wide{overflow:visible}
.ok{color:#1b7f3b;font-weight:600}.bad{color:#b3261e;font-weight:600}
figure{margin:1.2em 0 2em;padding:0}figure img{max-width:100%;height:auto;border:1px solid #eceef3}
figcaption{font-size:.9em;color:#333;margin-top:.35em}figcaption b{color:#000}
.cards{display:flex;flex-wrap:wrap;gap:.7em;margin:1em 0}
.card{border:1px solid #dfe3ec;border-radius:6px;padding:.5em .9em;min-width:11em;background:#fbfcfe}
.card .v{font-size:1.35em;font-weight:650}.card .k{font-size:.8em;color:#555}
ul.warn li{color:#8a4b00}code{font-size:.9em;background:#f3f4f8;padding:0 .2em}
.warnbox{border:1px solid #f0c36d;background:#fff8e6;border-radius:6px;padding:.5em .9em;margin:1em 0}
.note{color:#555;font-size:.9em}
@media print{nav{display:none}main{max-width:none}.scroll{max-height:none;overflow:visible;display:block}.wide{overflow:visible}tr{break-inside:avoid}thead{display:table-header-group}}
"""


def _figure_html(fig: ReportFigure, number: int, png: bytes) -> str:
    data = base64.b64encode(png).decode("ascii")
    return (f"<figure id='{html.escape(fig.id)}'><img alt='{html.escape(fig.title)}' "
            f"src='data:image/png;base64,{data}'><figcaption><b>Figure {number}. {html.escape(fig.title)}.</b> "
            f"{html.escape(fig.caption)}</figcaption></figure>")


def page(title: str, subtitle: str, sections: Sequence[Section], render: Any) -> str:
    """The whole HTML document.

    Args:
        title, subtitle: page heading.
        sections: the content.
        render: figure → PNG bytes (:func:`sysid.render.fig_common.figure_png`).
    """
    toc = "".join(f"<li><a href='#{html.escape(s.id)}'>{html.escape(s.title)}</a></li>" for s in sections)
    body = []
    number = 0
    for s in sections:
        body.append(f"<section id='{html.escape(s.id)}'><h2>{html.escape(s.title)}</h2>")
        for part in s.parts:
            if isinstance(part, ReportFigure):
                number += 1
                body.append(_figure_html(part, number, render(part.figure)))
            else:
                body.append(part)
        body.append("</section>")
    return ("<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
            "<meta name='viewport' content='width=device-width, initial-scale=1'>"
            f"<title>{html.escape(title)}</title><style>{_CSS}</style></head><body><main>"
            f"<h1>{html.escape(title)}</h1><p class='sub'>{html.escape(subtitle)}</p>"
            f"<nav><ol>{toc}</ol></nav>{''.join(body)}</main></body></html>\n")


def metric_table(runs: dict[str, Any], keys: list[tuple[str, str]]) -> str:
    """A table of metrics, one column per run (label → run), one row per (label, metric key), and the
    runs' goals last (met, MISSED, or none for a comparison run)."""
    rows = []
    for label, key in keys:
        rows.append([label] + [_metric(run.metrics, key) for run in runs.values()])
    rows.append(["goal"] + [goal_text(run.goal) for run in runs.values()])
    return table(["metric"] + list(runs), rows)


def goal_text(goal: dict[str, Any] | None) -> str:
    """A run's goal as one line: met or MISSED, what, value, sense, limit (or none for a comparison run)."""
    if not goal:
        return "none (comparison run)"
    return f"{'met' if goal.get('met') else 'MISSED'}: {goal.get('what')} {fmt(goal.get('value'))} " \
           f"{goal.get('sense')} {fmt(goal.get('limit'))}"


def _metric(metrics: dict[str, Any], key: str) -> str:
    value = metrics.get(key)
    if isinstance(value, dict):
        return ", ".join(f"{k} {fmt(v, 3)}" for k, v in value.items())
    if isinstance(value, list):
        return ", ".join(fmt(v, 4) for v in value)
    return fmt(value)
