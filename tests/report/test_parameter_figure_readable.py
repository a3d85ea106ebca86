"""Issue 14: the parameter figures' tick labels were ~5 px for 72 names; the text read θ_u with a
literal underscore and raw θ̇_{k−1}."""

from __future__ import annotations

from pathlib import Path

from sysid.report.analysis import ParameterRow
from sysid.report.fig_fit import PER_ROW, plot_parameters

ROOT = Path(__file__).resolve().parents[2]


def test_72_parameters_are_split_into_readable_rows():
    rows = [ParameterRow(f"link{k // 10}.p{k % 10}", 1.0, 1.1, 0.5, 1.5, 0.01, 1.05, "") for k in range(72)]
    rows += [ParameterRow(f"j{k}.fv", 1.0, 1.2, 0.0, float("inf"), 0.1, 1.0, "") for k in range(6)]
    fig = plot_parameters(rows)
    labelled = [ax for ax in fig.axes if ax.get_xticklabels()]
    names = [t.get_text() for ax in labelled for t in ax.get_xticklabels()]
    assert sorted(names) == sorted(r.name for r in rows)  # every parameter once
    for ax in labelled:
        ticks = ax.get_xticklabels()
        assert len(ticks) <= PER_ROW and min(t.get_fontsize() for t in ticks) >= 7  # 7 pt ≈ 9.7 px at 100 dpi


def test_report_text_has_no_raw_tex_subscripts():
    for name in ("sections.py", "sections_fit.py", "sections_runtime.py"):
        text = (ROOT / "sysid" / "report" / name).read_text(encoding="utf-8")
        for raw in ("θ_u", "θ_l", "θ̇_{", "τ̂_ext", "τ_ext"):
            assert raw not in text, (name, raw)
