"""Exports of a URDF copied to a scratch folder (the UR5's meshes are package:// URIs): they load in
MuJoCo and pinocchio with their meshes from where they are written, or are refused saying why."""

from __future__ import annotations

import json
import re
import shutil

import mujoco
import pytest

from sysid.errors import ModelError
from sysid.export import export_params
from sysid.model import robot_from_urdf

from tests.collision.mesh_checks import assert_exports_load
from tests.export.engines import ERD_ARMS, VENDOR_MOTORS, erd_robots, fit_params
from tests.helpers import run_cli

#: Collision meshes of ur5_robot.urdf (the ee_link's is a box).
UR5_COLLISION_MESHES = 7


@pytest.fixture(scope="module")
def ur5_params(tmp_path_factory):
    folder = tmp_path_factory.mktemp("ur5_export")
    shutil.copy(erd_robots() / ERD_ARMS["ur5"], folder / "ur5_robot.urdf")
    robot = robot_from_urdf(folder / "ur5_robot.urdf", VENDOR_MOTORS)
    path, _ = fit_params(robot, folder, "lmi", seconds=6.0)
    return path


def _with_urdf(params, tmp_path, old: str, new: str):
    content = json.loads(params.read_text())
    content["robot_urdf"] = content["robot_urdf"].replace(old, new)
    out = tmp_path / "edited.json"
    out.write_text(json.dumps(content))
    return out


def test_urdf_and_mjcf_of_a_copied_urdf_load_with_their_meshes(ur5_params, tmp_path):
    urdf, mjcf = tmp_path / "out" / "arm.urdf", tmp_path / "out" / "arm.xml"
    urdf.parent.mkdir()
    su, sm = export_params(ur5_params, "urdf", urdf), export_params(ur5_params, "mjcf", mjcf)
    assert_exports_load([urdf, mjcf], UR5_COLLISION_MESHES)
    assert [entry["engine"].split()[0] for entry in su["loads"]] == ["mujoco", "pinocchio"] and su["loads_in_mujoco"]
    assert su["loads"][0]["counts"]["meshes"] == 7 and su["dropped_meshes"] == []
    # the MJCF leaves out the 7 COLLADA visuals (MuJoCo does not read .dae) and says so, grouped
    assert sm["missing_meshes"] == 0 and len(sm["dropped_meshes"]) == 7
    assert sm["dropped_lines"] == [sm["dropped_lines"][0]] and ".dae" in sm["dropped_lines"][0]
    text = urdf.read_text()
    assert "package://" not in text and "\n\n" not in text  # no runs of blank lines
    assert not re.search(r"<(gazebo|transmission|collision|visual)\s*/>", text)  # no emptied block


def test_copy_meshes_makes_an_export_that_moves_with_its_folder(ur5_params, tmp_path):
    out = tmp_path / "out" / "arm.xml"
    out.parent.mkdir()
    summary = export_params(ur5_params, "mjcf", out, copy_meshes=True)
    assert summary["mesh_folder"] == str(tmp_path / "out" / "arm_meshes")
    assert len(summary["copied_meshes"]) == 7 and all(m.startswith("arm_meshes/") for m in summary["copied_meshes"])
    moved = tmp_path / "elsewhere"
    shutil.move(tmp_path / "out", moved)
    model = mujoco.MjModel.from_xml_path(str(moved / "arm.xml"))  # relative paths, found from its new folder
    assert model.nmesh == 7


def test_a_mesh_not_found_is_refused_then_forced(ur5_params, tmp_path):
    params = _with_urdf(ur5_params, tmp_path, "package://example-robot-data/", "package://no_such_pkg/")
    out = tmp_path / "arm.urdf"
    with pytest.raises(ModelError, match=r"14 mesh\(es\) of the source URDF not found.*no_such_pkg.*--package-dir"):
        export_params(params, "urdf", out)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["edited.json"]  # nothing written, no temporary
    forced = export_params(params, "urdf", out, force=True)
    assert forced["missing_meshes"] == 14 and "package 'no_such_pkg' not found" in forced["dropped_lines"][0]
    assert mujoco.MjModel.from_xml_path(str(out)).nmesh == 0  # loads, without the meshes it said it dropped


@pytest.mark.slow  # three CLI runs (~3 s each on a shared 2-core machine)
def test_an_export_mujoco_refuses_is_exit_2_unless_forced(ur5_params, tmp_path):
    # a COLLADA collision mesh: found, but MuJoCo has no decoder for it
    collision = "package://example-robot-data/robots/ur_description/meshes/ur5/collision/wrist3.stl"
    params = _with_urdf(ur5_params, tmp_path, collision, collision.replace("collision/wrist3.stl", "visual/wrist3.dae"))
    result = run_cli("export", str(params), "--format", "urdf", "-o", str(tmp_path / "arm.urdf"))
    assert result.returncode == 2 and "does not load in mujoco" in result.stderr and "--force" in result.stderr
    assert not (tmp_path / "arm.urdf").exists()
    forced = run_cli("export", str(params), "--format", "urdf", "-o", str(tmp_path / "arm.urdf"), "--force")
    assert forced.returncode == 0 and "DOES NOT LOAD in mujoco" in forced.stdout
    check = run_cli("check", str(tmp_path / "arm.urdf"))
    assert check.returncode == 2 and "does not load in mujoco" in check.stderr
