"""The report's collision section: clearance per pair over time and the closest pose."""

from __future__ import annotations

import numpy as np

from sysid.collision import collision_geometry
from sysid.excitation import excite
from sysid.model import load_robot
from sysid.report.fig_collision import plot_clearance, plot_closest_pose
from sysid.report.inputs import collect_run
from sysid.report.sections import Context
from sysid.report.sections_collision import collision_section


def test_section_has_both_figures_and_the_paper_clearance(tmp_path):
    excite(load_robot("ever6"), tmp_path / "traj.csv")
    section = collision_section(Context(collect_run(tmp_path)))
    ids = [getattr(p, "id", None) for p in section.parts]
    assert "fig-clearance" in ids and "fig-closest-pose" in ids
    assert "45" in section.parts[0]  # the table: 45.0 mm, upper arm beside the chest


def test_closest_pose_marks_the_closest_pair():
    geometry = collision_geometry(load_robot("ever6"))
    fig = plot_closest_pose(geometry, np.zeros(geometry.robot.full_model.nq))
    assert "chest" in fig.axes[0].get_title() and "45.0 mm" in fig.axes[0].get_title()
    t = np.linspace(0, 1, 5)
    fig = plot_clearance(t, np.outer(np.ones(5), [0.1, 0.05, 0.2]), ["a", "b", "c"], margin=0.03)
    assert len(fig.axes[0].lines) == 3 + 2  # three pairs, contact line, margin line
