"""``sysid excite`` on a meshed arm copied to a scratch folder (the UR5 of example-robot-data): the
clearance is computed on its meshes, nothing unchecked, and the report's figure shows real pairs."""

from __future__ import annotations

import json
import re
import shutil

import pytest

from tests.collision.mesh_checks import assert_mesh_clearance_finite
from tests.export.engines import ERD_ARMS, erd_robots
from tests.helpers import run_cli


@pytest.mark.slow  # one optimised design (~15-60 s on a shared 2-core machine) and one report
def test_ur5_optimized_excite_checks_its_meshes_and_the_report_shows_the_pairs(tmp_path):
    shutil.copy(erd_robots() / ERD_ARMS["ur5"], tmp_path / "ur5_robot.urdf")
    result = run_cli("excite", str(tmp_path / "ur5_robot.urdf"), "--preset", "optimized", "--json",
                     "-o", str(tmp_path / "traj.csv"), "--time-limit", "600")
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    assert_mesh_clearance_finite(summary, mesh_elements=7)
    assert summary["clearance_pairs"] == 17 and summary["clearance_status"] == "ok"
    assert summary["min_clearance_m"] >= summary["clearance_threshold_m"] == summary["clearance_margin_m"] == 0.03
    report = run_cli("report", str(tmp_path), "-o", str(tmp_path / "report.html"))
    assert report.returncode == 0, report.stderr
    html = (tmp_path / "report.html").read_text()
    section = html[html.index("<section id='collision'>"):]
    section = section[:section.index("</section>")]
    assert "fig-clearance" in section and "fig-closest-pose" in section
    assert "collision0 | " in section and "convex hull(s) of meshes" in section and "chest" not in section
    assert re.search(r"ok \(30 mm required, every element checked\)", section)
