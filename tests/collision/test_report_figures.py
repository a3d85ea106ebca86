"""The report's collision section: clearance per pair over time and the closest pose."""

from __future__ import annotations

import numpy as np
import pytest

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


@pytest.mark.slow  # a design, its check and two figures of a meshed arm (~3 s)
def test_section_of_a_meshed_arm_shows_real_pairs_and_says_what_its_shapes_are(tmp_path):
    import shutil

    from tests.export.engines import ERD_ARMS, erd_robots

    shutil.copy(erd_robots() / ERD_ARMS["ur5"], tmp_path / "ur5_robot.urdf")
    robot = load_robot(str(tmp_path / "ur5_robot.urdf"))
    excite(robot, tmp_path / "traj.csv", "random", periods=1, seed=2)
    section = collision_section(Context(collect_run(tmp_path)))
    figures = {p.id: p for p in section.parts if hasattr(p, "id")}
    assert set(figures) == {"fig-clearance", "fig-closest-pose"}
    caption = figures["fig-clearance"].caption
    assert "17 checked pairs (7 convex hull(s) of meshes, 1 box(es))" in caption and "chest" not in caption
    assert "Every element checked" in caption and "30 mm asked for" in caption
    table = section.parts[0]
    assert "collision0 | " in table and "inf" not in table and "ok (30 mm required, every element checked)" in table
    pose = plot_closest_pose(collision_geometry(robot), robot.q_full(np.zeros((1, 6)))[0])
    assert len(pose.axes[0].collections) >= 7  # one face collection per mesh hull, not one dot


def test_section_of_an_arm_whose_meshes_are_not_found_is_never_ok(tmp_path):
    from tests.collision.mesh_checks import mesh_urdf

    robot = load_robot(str(mesh_urdf(tmp_path / "arm.urdf", "package://no_such_pkg/hand.stl")))
    excite(robot, tmp_path / "traj.csv", "random", periods=1, seed=1, force=True)
    section = collision_section(Context(collect_run(tmp_path)))
    assert not any(hasattr(p, "id") for p in section.parts)  # no figure with nothing to show
    text = " ".join(str(p) for p in section.parts)
    assert "NOT CHECKED (1 collision element(s) NOT checked)" in text and "ok (" not in text
    assert "1 collision element(s) not checked" in text and "no checked collision pair" in text
