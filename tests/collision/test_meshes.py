"""Mesh collision elements checked as convex hulls: the UR5 of example-robot-data copied to a scratch
folder as a user would, ``package://`` through --package-dir and ROS_PACKAGE_PATH, and --collision."""

from __future__ import annotations

import shutil

import numpy as np
import pinocchio as pin
import pytest

from sysid.collision import check_clearance, collision_geometry
from sysid.collision.gradient import ClearanceModel
from sysid.excitation.clearance_constraint import ClearanceConstraint
from sysid.model import load_robot

from tests.collision.mesh_checks import cube_obj, mesh_urdf
from tests.export.engines import ERD_ARMS, erd_robots

#: The UR5's elbow folded to 166 deg: the upper arm's hull runs 86 mm into the wrist 2 hull.
FOLDED = np.array([0.0, 0.0, 2.9, 0.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def ur5(tmp_path_factory):
    folder = tmp_path_factory.mktemp("ur5")
    shutil.copy(erd_robots() / ERD_ARMS["ur5"], folder / "ur5_robot.urdf")
    robot = load_robot(str(folder / "ur5_robot.urdf"))
    return robot, collision_geometry(robot)


def test_ur5_meshes_are_checked_as_convex_hulls_with_nothing_unchecked(ur5):
    robot, geometry = ur5
    kinds = [s.kind for s in geometry.shapes]
    assert kinds.count("convex") == 7 and kinds.count("box") == 1  # 7 STL meshes, the ee_link box
    assert geometry.unchecked == ()
    # 8 shapes on 7 bodies (ee_link is fixed to wrist_3_link): 28 - 6 parent/child - 1 same body
    # - 4 two joints apart closer than 3 cm at q = 0 (e.g. base and upper arm, 14 mm)
    assert geometry.n_pairs == 17
    reasons = {r for _, _, r in geometry.allowed}
    assert "parent and child" in reasons and "same rigid body" in reasons


@pytest.mark.slow  # pinocchio builds the full meshes' BVHs (~1.5 s)
def test_ur5_hull_vertices_are_mesh_vertices_at_their_pose(ur5):
    # pinocchio's own URDF geometry (the full meshes, placed by pinocchio) against sysid's hulls:
    # qhull keeps input points, so every hull vertex is a mesh vertex in the world frame
    from scipy.spatial import cKDTree

    robot, geometry = ur5
    model = robot.full_model
    share = erd_robots().parents[1]
    gm = pin.buildGeomFromUrdf(model, robot.source, pin.GeometryType.COLLISION, package_dirs=[str(share)])
    data, q = model.createData(), robot.q_full(FOLDED[None, :])[0]
    gd = pin.GeometryData(gm)
    pin.updateGeometryPlacements(model, data, gm, gd, q)
    cm = ClearanceModel(geometry)
    cm.distances(q)
    for k, shape in enumerate(geometry.shapes):
        if shape.kind != "convex":
            continue
        obj = next(i for i, o in enumerate(gm.geometryObjects) if o.name.startswith(shape.link))
        mesh = gm.geometryObjects[obj].geometry
        verts = np.asarray(mesh.vertices()) @ gd.oMg[obj].rotation.T + gd.oMg[obj].translation
        hull = np.asarray(shape.points) @ cm.gd.oMg[k].rotation.T + cm.gd.oMg[k].translation
        # 1e-9 m: the same float vertices through two placements (round-off of a 4x4 product)
        assert cKDTree(verts).query(hull)[0].max() < 1e-9, shape.name


def test_ur5_clearance_at_one_pose_is_finite_and_the_folded_elbow_collides(ur5):
    robot, geometry = ur5
    t = np.array([0.0, 0.01])
    report = check_clearance(geometry, t, np.zeros((2, 6)), np.zeros((2, 6)), np.zeros((2, 6)), 0.03)
    assert report.status == "ok" and report.n_shapes == 8 and report.n_mesh_hulls == 7
    # at q = 0 the closest pair is wrist 1 against the ee_link box, 51.9 mm (coal GJK on the hull)
    assert report.closest[0] == "wrist_1_link/collision0 | ee_link/collision0"
    assert 0.045 < report.min_clearance < 0.06
    folded = check_clearance(geometry, t, np.tile(FOLDED, (2, 1)), np.zeros((2, 6)), np.zeros((2, 6)), 0.03)
    assert folded.collides and folded.status == "collision"
    assert folded.closest[0] == "upper_arm_link/collision0 | wrist_2_link/collision0"
    assert folded.min_clearance < -0.05  # penetration depth (signed distance, EPA)


def test_ur5_mesh_clearance_gradient_matches_finite_differences(ur5):
    robot, geometry = ur5
    constraint = ClearanceConstraint(ClearanceModel(geometry), 0.03)
    q = np.array([[0.3, -1.0, 2.5, 1.2, 0.5, 0.4]])  # elbow bent: the upper arm and wrist 2 hulls 39 mm apart
    s, grad = constraint.values_and_gradients(robot, q)
    eps = 1e-5
    numeric = np.array([(constraint.values(robot, q + eps * e)[0] - constraint.values(robot, q - eps * e)[0])
                        / (2 * eps) for e in np.eye(6)])
    # central differences of the soft-min over hull distances: GJK's 1e-9 m tolerance gives at
    # most ~1e-9/1e-5 = 1e-4 m/rad of noise (measured 1e-9); the elbow's entry is -0.28 m/rad
    assert np.max(np.abs(grad[0] - numeric)) < 1e-4
    assert grad[0][2] < -0.1


def test_package_uri_found_through_package_dir_and_ros_package_path(tmp_path, monkeypatch):
    pkgs = tmp_path / "pkgs"
    (pkgs / "mypkg" / "meshes").mkdir(parents=True)
    cube_obj(pkgs / "mypkg" / "meshes" / "cube.obj")
    (tmp_path / "arm").mkdir()
    urdf = mesh_urdf(tmp_path / "arm" / "arm.urdf", "package://mypkg/meshes/cube.obj")
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    robot = load_robot(str(urdf))
    lost = collision_geometry(robot)
    assert len(lost.unchecked) == 1 and "package 'mypkg' not found" in lost.unchecked[0]
    assert "--package-dir" in lost.unchecked[0]
    found = collision_geometry(robot, package_dirs=[pkgs])
    assert found.unchecked == () and [s.kind for s in found.shapes].count("convex") == 1
    monkeypatch.setenv("ROS_PACKAGE_PATH", f"/nonexistent:{pkgs}")
    assert collision_geometry(robot).unchecked == ()


def test_collision_yaml_extends_per_link_and_replaces_whole(tmp_path, ur5):
    robot, _ = ur5
    extend = tmp_path / "extend.yaml"
    extend.write_text("mode: extend\nlinks:\n  upper_arm_link:\n"
                      "    - {name: arm, capsule: {radius: 0.06, from: [0, 0, 0], to: [0, 0, 0.425]}}\n"
                      "  ee_link: []\n")
    geometry = collision_geometry(robot, collision=extend)
    names = {s.name: s.kind for s in geometry.shapes}
    assert names["upper_arm_link/arm"] == "capsule" and "upper_arm_link/collision0" not in names
    assert names["forearm_link/collision0"] == "convex" and not any(n.startswith("ee_link") for n in names)
    replace = tmp_path / "replace.yaml"
    replace.write_text("links:\n  forearm_link:\n    - {name: housing, mesh: {file: cube.obj, scale: [0.1, 0.1, 0.1]}}\n"
                       "  wrist_3_link:\n    - {name: tool, sphere: {radius: 0.05, center: [0, 0.1, 0]}}\n")
    cube_obj(tmp_path / "cube.obj")  # relative to the YAML's folder
    only = collision_geometry(robot, collision=replace)
    assert [(s.name, s.kind) for s in only.shapes] == [("forearm_link/housing", "convex"), ("wrist_3_link/tool", "sphere")]
    assert np.allclose(np.abs(only.shapes[0].points), 0.05)  # a 10 cm cube's corners
