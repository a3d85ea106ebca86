"""Honest exports: refusals in one line, --allow-inconsistent, round-off projection, kept limits, MJCF merge."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from sysid.export import export_params
from sysid.regressor.identified import IdentifiedModel
from sysid.model import robot_from_urdf

from tests.export.engines import fit_params
from tests.helpers import assert_one_line_error, random_chain_urdf, run_main


@pytest.fixture(scope="module")
def chain(tmp_path_factory):
    """A 3-joint random chain, every joint identified (LMI fit on a short log), and its params.json."""
    folder = tmp_path_factory.mktemp("chain")
    urdf = folder / "chain.urdf"
    urdf.write_text(random_chain_urdf(3, seed=8))
    motors = {"defaults": {"gear_ratio": 50, "torque_constant": 0.1, "rotor_inertia": 2e-5, "current_limit": 5.0}}
    robot = robot_from_urdf(urdf, motors)
    path, _ = fit_params(robot, folder, "lmi", seconds=8.0)
    return robot, path, folder


def _edited(path, tmp_path, edit):
    content = json.loads(path.read_text())
    edit(content)
    out = tmp_path / "edited.json"
    IdentifiedModel.from_dict(content).save(out)
    return out


def _set(content, name, value):
    next(p for p in content["parameters"] if p["name"] == name)["value"] = value


def test_negative_inertia_is_refused_in_one_line(chain, tmp_path):
    _, path, _ = chain
    bad = _edited(path, tmp_path, lambda c: _set(c, "l2.Izz", -0.0114))
    out = tmp_path / "x.urdf"
    assert_one_line_error(run_main("export", str(bad), "--format", "urdf", "-o", str(out)), "l2",
                          "--consistency lmi")
    assert not out.exists()
    result = run_main("export", str(bad), "--format", "urdf", "-o", str(out), "--allow-inconsistent")
    assert result.returncode == 0 and "warning" in result.stderr and "l2" in result.stderr
    assert 'izz="-0.0114"' not in out.read_text()  # about the COM it differs, but it is negative and written
    with pytest.raises(ValueError):
        mujoco.MjModel.from_xml_path(str(out))  # MuJoCo refuses it, as the warning says
    assert "NOT PHYSICAL" in out.read_text()


def test_round_off_is_projected_and_its_cost_reported(chain, tmp_path):
    robot, path, _ = chain

    def edit(content):
        content["friction"]["j1"]["fc"] = -1e-8  # what ipopt leaves
        link = next(i for i, p in enumerate(content["parameters"]) if p["name"] == "l1.m")
        phi = np.array([content["parameters"][link + i]["value"] for i in range(10)])
        inertia = pin.Inertia.FromDynamicParameters(phi)
        moments, axes = np.linalg.eigh(inertia.inertia)
        moments[2] = moments[0] + moments[1]  # exactly on the boundary: A + B = C
        flat = pin.Inertia(inertia.mass, inertia.lever, axes @ np.diag(moments) @ axes.T).toDynamicParameters()
        for i in range(10):
            content["parameters"][link + i]["value"] = float(flat[i])

    edited = _edited(path, tmp_path, edit)
    out = tmp_path / "p.urdf"
    with pytest.warns(UserWarning, match="torque changes by at most"):
        summary = export_params(edited, "urdf", out)
    assert {"l1", "j1.fc"} <= set(summary["projected"])  # ipopt itself leaves other fv, fc at -1e-9
    assert 0 < summary["projection_cost_nm"] < 1e-6  # 1e-8 N·m of Coulomb plus 1e-9 of a link's inertia
    assert 'friction="0.0"' in out.read_text()
    pin.buildModelFromUrdf(str(out))  # pinocchio refused friction="-1e-08" before
    mujoco.MjModel.from_xml_path(str(out))  # and MuJoCo the boundary link


def test_provenance_and_what_urdf_cannot_hold(chain, tmp_path):
    _, path, _ = chain
    out = tmp_path / "c.urdf"
    export_params(path, "urdf", out)
    text = out.read_text()
    content = json.loads(path.read_text())
    assert content["fit"]["inputs"][0]["sha256"] in text and content["created"] in text
    assert "cannot hold the armature" in text and "training RMSE" in text


def test_limits_from_the_motors_file_are_kept(tmp_path):
    """The Kinova Gen3 case: continuous-like joints whose limits only the motors file gives."""
    text = random_chain_urdf(2, seed=3).replace('lower="-2.5" upper="2.5" ', "")  # URDF limits [0, 0]
    urdf = tmp_path / "nolimits.urdf"
    urdf.write_text(text)
    motors = {"defaults": {"gear_ratio": 100, "torque_constant": 0.05, "current_limit": 4.0,
                           "limits": {"lower_deg": -170, "upper_deg": 170}}}
    robot = robot_from_urdf(urdf, motors)
    path, _ = fit_params(robot, tmp_path, "lmi", seconds=6.0)
    assert IdentifiedModel.load(path).rebuild_robot().limits[0].upper == pytest.approx(np.radians(170))
    mjcf = tmp_path / "k.xml"
    export_params(path, "mjcf", mjcf)
    mj = mujoco.MjModel.from_xml_path(str(mjcf))
    np.testing.assert_allclose(mj.jnt_range[0], np.radians([-170, 170]), rtol=1e-12)


def test_merge_keeps_geometry_and_replaces_dynamics(chain, tmp_path):
    robot, path, folder = chain
    # the user's MJCF: MuJoCo's own conversion of the URDF, with a geom added to a link
    mj = mujoco.MjModel.from_xml_path(str(folder / "chain.urdf"))
    user = tmp_path / "user.xml"
    mujoco.mj_saveLastXML(str(user), mj)
    text = user.read_text().replace('<joint name="j2"', '<geom name="paint" type="sphere" size="0.02"/>\n'
                                                        '<joint name="j2"', 1)
    user.write_text(text)
    out = tmp_path / "merged.xml"
    summary = export_params(path, "mjcf", out, merge=user)
    assert summary["inconsistent"] == []
    merged = mujoco.MjModel.from_xml_path(str(out))
    assert merged.geom("paint").size[0] == pytest.approx(0.02) and user.read_text() == text  # input unchanged
    params = IdentifiedModel.load(path)
    fr = params.friction_arrays()
    for k, joint in enumerate(params.joints):
        dof = merged.jnt_dofadr[merged.joint(joint).id]
        assert merged.dof_damping[dof] == max(fr["fv"][k], 0.0)  # ipopt round-off below 0 is projected
        assert merged.dof_armature[dof] == params.armature()[k]
        assert merged.body_mass[merged.jnt_bodyid[merged.joint(joint).id]] == pytest.approx(
            params.value(f"{params.links[k]}.m"), rel=1e-15)
    assert merged.nu == 3
    # a model of another robot is refused, not mis-merged
    other = tmp_path / "other.xml"
    other.write_text(text.replace('<joint name="j2"', '<joint name="j2" pos="0.1 0 0"', 1))
    assert_one_line_error(run_main("export", str(path), "--format", "mjcf", "--merge", str(other), "-o",
                                   str(tmp_path / "o.xml")), "j2", "same URDF")
