"""The HTML helpers, folder discovery, and a report of a folder that holds only part of a run."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sysid.dataset import write_dataset
from sysid.errors import InputError
from sysid.report import build_report, collect_run, write_report
from sysid.render.html import fmt, table
from sysid.scenarios import scenario_dataset

from tests.report.test_scenario_runs import _result


def test_fmt_spells_out_missing_and_infinite_values():
    assert fmt(None) == fmt(math.nan) == "–"
    assert fmt(math.inf) == "∞" and fmt(-math.inf) == "−∞"
    assert fmt(np.int64(20240607)) == "20240607" and fmt(True) == "yes"
    assert fmt(0.123456) == "0.1235" and fmt("<b>") == "&lt;b&gt;"


def test_table_escapes_text_and_right_aligns_numbers():
    text = table(["a", "b"], [("<x>", 1.5)], row_classes=["flag"])
    assert "&lt;x&gt;" in text and "<td class='n'>1.5</td>" in text and "<tr class='flag'>" in text


def test_collect_run_refuses_a_missing_or_empty_folder(tmp_path):
    with pytest.raises(InputError, match="no such folder"):
        collect_run(tmp_path / "nope")
    with pytest.raises(InputError, match="holds no sysid output"):
        collect_run(tmp_path)


def test_a_partial_folder_gives_a_report_with_notes(tmp_path):
    write_dataset(scenario_dataset(_result()), tmp_path / "alpha_off.mcap")
    (tmp_path / "broken.mcap").write_bytes(b"not an mcap file")
    report = build_report(tmp_path)
    assert report.figure_ids == ()
    assert any("no params.json" in w for w in report.warnings)
    assert any(w.startswith("broken.mcap: not read") for w in report.warnings)
    assert any("alpha runs" in w for w in report.warnings)
    written = write_report(tmp_path, tmp_path / "partial.html")
    html = written.html.read_text(encoding="utf-8")
    assert "no params.json" in html and "<figure" not in html
    assert written.summary()["missing_figures"]  # every figure of a full run is missing


def test_bad_output_names_write_nothing(tmp_path):
    write_dataset(scenario_dataset(_result()), tmp_path / "alpha_off.mcap")
    with pytest.raises(InputError, match="expected a .html"):
        write_report(tmp_path, tmp_path / "report.txt")
    with pytest.raises(InputError, match="expected a .pdf"):
        write_report(tmp_path, tmp_path / "report.html", pdf=tmp_path / "report.png")
    with pytest.raises(InputError, match="does not exist"):
        write_report(tmp_path, tmp_path / "missing" / "report.html")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["alpha_off.mcap"]
