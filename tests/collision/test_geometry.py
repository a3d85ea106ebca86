"""Collision geometry: bundled shapes, the allowed-pairs rule, URDF <collision>, YAML errors."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from sysid.collision import collision_geometry, load_environment, parse_shape, urdf_collision_shapes
from sysid.collision.gradient import ClearanceModel
from sysid.errors import InputError
from sysid.model import load_robot, parse_joint_list


@pytest.fixture(scope="module")
def ever6():
    return collision_geometry(load_robot("ever6", joints=parse_joint_list("all")))


def test_ever6_pairs_follow_the_rule(ever6):
    pairs = set(ever6.pair_names())
    allowed = {(a, b): r for a, b, r in ever6.allowed}
    assert allowed[("r_link1", "r_link2")] == "parent and child"
    assert allowed[("r_link1", "torso")] == "parent and child"
    assert allowed[("r_link3", "r_link5")].startswith("two joints apart")  # the elbow housing joins them
    assert "torso/chest | r_link6/link6" in pairs and "r_link6/link6 | l_link6/link6" in pairs
    assert "r_link2/link2 | r_link4/link4" in pairs  # two joints apart but 12.5 cm at the reference pose
    assert not any(p.startswith("torso/chest | torso") for p in pairs)


def test_reference_pose_is_clear_and_hanging_arms_keep_the_chest_at_45_mm(ever6):
    model = ClearanceModel(ever6)
    d = model.distances(pin.neutral(ever6.robot.full_model))
    # arm axis at y = 0.215, upper-arm radius 0.04, chest half-width 0.13: 0.045 m (1e-9: GJK on a box)
    assert d.min() == pytest.approx(0.045, abs=1e-9)


def test_vsa_torso_geometry_is_clear_at_rest():
    geometry = collision_geometry(load_robot("vsa_torso"))
    d = ClearanceModel(geometry).distances(pin.neutral(geometry.robot.full_model))
    assert geometry.n_pairs > 10 and d.min() > 0.03


URDF = """<robot name="two"><link name="base"><collision><origin xyz="0 0 0.1"/><geometry><box size="0.2 0.2 0.2"/>
</geometry></collision></link><joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
<origin xyz="0 0 0.3"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
<link name="l1"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial>
<collision><origin xyz="0 0 0.1"/><geometry><cylinder radius="0.02" length="0.2"/></geometry></collision></link>
<joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.2"/><axis xyz="0 1 0"/>
<limit lower="-3" upper="3" effort="1" velocity="1"/></joint><link name="l2"><inertial><mass value="1"/>
<inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial><collision><origin xyz="0 0 0.15"/>
<geometry><sphere radius="0.03"/></geometry></collision></link></robot>"""


def test_urdf_collision_elements(tmp_path):
    shapes = urdf_collision_shapes(URDF)
    assert [s.kind for s in shapes] == ["box", "capsule", "sphere"]
    assert np.allclose(shapes[1].points, [[0, 0, 0], [0, 0, 0.2]])
    path = tmp_path / "two.urdf"
    path.write_text(URDF)
    geometry = collision_geometry(load_robot(str(path)))
    # base-l2 are two joints apart and 0.17 m apart at q = 0: checked; parent-child pairs are not
    assert geometry.pair_names() == ["base/collision0 | l2/collision0"]
    # folding l2 back onto the base (j2 = pi) puts the sphere at z = 0.35 above... j1 = 0, j2 = 2.6 rad
    model = ClearanceModel(geometry)
    q = np.array([0.0, 2.6])
    assert model.distances(q)[0] < model.distances(np.zeros(2))[0]


def test_urdf_mesh_not_found_is_refused_or_listed_as_unchecked(tmp_path):
    text = URDF.replace('<sphere radius="0.03"/>', '<mesh filename="hand.stl"/>')
    with pytest.raises(InputError, match="collision YAML"):
        urdf_collision_shapes(text)
    path = tmp_path / "mesh.urdf"
    path.write_text(text)
    geometry = collision_geometry(load_robot(str(path)))
    assert geometry.unchecked == (f"l2/collision0: mesh hand.stl: no such file (relative paths start at {tmp_path})",)
    assert "l2/collision0" not in [s.name for s in geometry.shapes]


def test_urdf_mesh_found_is_checked_as_its_convex_hull(tmp_path):
    # a unit-cube OBJ scaled to a 6 cm cube centred 0.15 m up l2 (where the sphere was): its hull
    # has the 8 corners; base-l2 at q = 0 is then 0.17 - 0.03 - ... checked, nothing unchecked
    corners = [(x, y, z) for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)]
    faces = [(1, 2, 4, 3), (5, 7, 8, 6), (1, 5, 6, 2), (3, 4, 8, 7), (1, 3, 7, 5), (2, 6, 8, 4)]
    (tmp_path / "cube.obj").write_text("".join(f"v {x} {y} {z}\n" for x, y, z in corners)
                                       + "".join("f " + " ".join(map(str, f)) + "\n" for f in faces))
    path = tmp_path / "mesh.urdf"
    path.write_text(URDF.replace('<sphere radius="0.03"/>', '<mesh filename="cube.obj" scale="0.06 0.06 0.06"/>'))
    geometry = collision_geometry(load_robot(str(path)))
    hull = next(s for s in geometry.shapes if s.name == "l2/collision0")
    assert geometry.unchecked == () and hull.kind == "convex"
    assert np.allclose(np.sort(hull.points[:, 2]), np.sort([0.15 + 0.03 * s for s in (-1, 1) * 4]))
    assert geometry.pair_names() == ["base/collision0 | l2/collision0"]


@pytest.mark.parametrize("entry, match", [
    ({"name": "a"}, "exactly one of"),
    ({"name": "a", "box": {"size": [1, 1]}}, "missing"),
    ({"name": "a", "sphere": {"radius": -1, "center": [0, 0, 0]}}, "radius must be > 0"),
    ({"name": "a", "plane": {"normal": [0, 0, 0], "offset": 0}}, "must not be zero"),
    ([1, 2], "a shape is a mapping"),
])
def test_bad_shapes_are_one_clear_error(entry, match):
    with pytest.raises(InputError, match=match):
        parse_shape(entry, "env.yaml: environment[0]")


def test_plane_normal_is_normalised_with_its_offset():
    s = parse_shape({"name": "t", "plane": {"normal": [0, 0, 2], "offset": -0.6}}, "x")
    assert np.allclose(s.normal, [0, 0, 1]) and s.offset == pytest.approx(-0.3)


def test_environment_file(tmp_path):
    path = tmp_path / "env.yaml"
    path.write_text("environment:\n  - {name: table, plane: {normal: [0, 0, 1], offset: -0.35}}\n"
                    "intended_contact: [table]\n")
    shapes, intended = load_environment(path)
    assert shapes[0].kind == "plane" and intended == ["table"]
    path.write_text("environment:\n  - {name: table, plane: {normal: [0, 0, 1], offset: -0.35}}\n"
                    "intended_contact: [desk]\n")
    with pytest.raises(InputError, match="intended_contact"):
        load_environment(path)
    with pytest.raises(InputError, match="cannot read"):
        load_environment(tmp_path / "missing.yaml")
