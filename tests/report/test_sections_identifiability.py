"""The report's Identifiability section (sysid/report/sections_identifiability.py), from params.json."""

from __future__ import annotations

import json

import pytest

from sysid.dataset import write_dataset
from sysid.model import load_robot
from sysid.regressor import Regressor

from tests.helpers import synthetic_dataset


@pytest.fixture(scope="module")
def fitted(tmp_path_factory):
    """A folder holding only a params.json of a short ever6 fit (given prior and cut-off: no cross-validation)."""
    from sysid.estimation import FitSettings, identify
    from sysid.estimation.identified import identified_model

    folder = tmp_path_factory.mktemp("ident_report")
    robot = load_robot("ever6")
    log = tmp_path_factory.mktemp("ident_logs") / "train.mcap"
    write_dataset(synthetic_dataset(robot, Regressor(robot).nominal(), seconds=12.0, seed=7), log)
    result, extra = identify(robot, [log], settings=FitSettings(prior=0.01, cutoff_hz=10.0))
    identified_model(result, extra).save(folder / "params.json")
    return folder


def test_the_html_shows_the_check_that_params_json_holds(fitted):
    from sysid.render.html import page
    from sysid.report import build_report

    block = json.loads((fitted / "params.json").read_text())["fit"]["identifiability"]
    report = build_report(fitted)
    assert "fig-identifiability" in report.figure_ids
    assert any(w.startswith("identifiability:") for w in report.warnings)  # directions left to the prior
    # the page as write_report renders it, this section only, the PNG not drawn (rendering is figure tests' job)
    section = [s for s in report.sections if s.id == "identifiability"]
    html = page(report.title, report.subtitle, section, lambda fig: b"PNG")
    assert "<section id='identifiability'>" in html and "<figure id='fig-identifiability'>" in html
    assert f"<b>{block['n_informed']} of {block['n_with_prior']}</b>" in html
    assert "Friction separability per joint" in html and "l_joint1" in html
    assert len(block["prior_decided"]) > 0 and "Directions the prior decides" in html  # 12 s at prior 0.01


def test_a_params_json_without_the_block_gives_no_section(fitted, tmp_path):
    from sysid.report import build_report

    params = json.loads((fitted / "params.json").read_text())
    del params["fit"]["identifiability"]
    (tmp_path / "params.json").write_text(json.dumps(params))
    report = build_report(tmp_path)
    assert "identifiability" not in [s.id for s in report.sections]
    assert "fig-identifiability" not in report.figure_ids
