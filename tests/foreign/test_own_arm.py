"""A robot sysid does not bundle, end to end through the CLI: nothing silently wrong.

Each test judges the run of the ``own_arm`` fixture (tests/foreign/conftest.py): an
example-robot-data arm copied to a scratch folder with a motors.yaml, then excite → record →
fit → report → export → check → replay.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from tests.foreign.own_arm import OwnArmRun, sysid


def test_every_step_exits_zero(own_arm: OwnArmRun):
    failed = {name: (s.rc, s.stderr[-400:]) for name, s in own_arm.steps.items() if s.rc != 0}
    assert not failed, failed


def test_params_json_carries_the_motors_the_fit_used(own_arm: OwnArmRun):
    """Per joint gear ratio, torque constant, rotor inertia, current limit and nominal friction, as motors.yaml gave them."""
    params = json.loads(own_arm.path("params.json").read_text())
    assert params["schema"] == "sysid.params/2"
    given = yaml.safe_load(own_arm.motors.read_text())["joints"]
    for joint in params["joints"]:
        stored, motor = params["drives"][joint], given[joint]
        for key in ("gear_ratio", "torque_constant", "rotor_inertia", "current_limit"):
            assert stored[key] == motor[key], (joint, key)  # the same floats, written by json
        assert {k: stored["friction"][k] for k in motor["friction"]} == motor["friction"]
        assert stored["limits"]["lower"] < stored["limits"]["upper"]


def test_the_report_rmse_is_the_fit_rmse(own_arm: OwnArmRun):
    """The report rebuilds the robot from params.json with its motors: its RMSE is the fit's."""
    fit = json.loads(own_arm.path("params.json").read_text())["fit"]["train"]
    (train,) = [r for r in own_arm.steps["report"].json["rmse"] if r["role"] == "train"]
    # the report recomputes the fit's residual on the same samples with the same model, so the
    # two agree to rounding (1e-9 relative); the issue asks 1 %
    assert train["rmse_total"] == pytest.approx(fit["rmse_total"], rel=1e-9)
    assert train["rmse_per_joint"] == pytest.approx(fit["rmse_per_joint"], rel=1e-9)
    assert train["file"] == "train.mcap"


@pytest.mark.parametrize("model", ["params", "nominal"])
def test_replay_without_motors_equals_replay_with_them(own_arm: OwnArmRun, model: str):
    """params.json carries the motors: leaving --motors out changes nothing, and says nothing."""
    suffix = "" if model == "params" else "_nominal"
    bare, given = own_arm.steps[f"replay{suffix}"], own_arm.steps[f"replay{suffix}_motors"]
    assert bare.rc == 0 and given.rc == 0, (bare.stderr, given.stderr)
    assert bare.json["residual_rms"] == given.json["residual_rms"]  # the same model: the same numbers
    assert bare.json["residual_rms_per_joint"] == given.json["residual_rms_per_joint"]
    assert not [w for w in bare.warnings() if "no motors" in w]
    assert math.isfinite(bare.json["residual_rms"]) and bare.json["residual_rms"] > 0


def test_a_motors_file_that_disagrees_is_refused(own_arm: OwnArmRun, tmp_path):
    """One line naming the field and the joint; nothing written."""
    motors = yaml.safe_load(own_arm.motors.read_text())
    joint = next(iter(motors["joints"]))
    motors["joints"][joint]["gear_ratio"] *= 1.5
    (tmp_path / "other.yaml").write_text(yaml.safe_dump(motors))
    out = tmp_path / "replay.mcap"
    step = sysid("replay", own_arm.urdf, "--motors", tmp_path / "other.yaml", *own_arm.arm.joint_args(),
                 own_arm.path("train.mcap"), "--params", own_arm.path("params.json"), "-o", out)
    errors = [line for line in step.stderr.splitlines() if line.startswith("sysid: error:")]
    assert step.rc == 2 and len(errors) == 1 and step.stdout == "", step.stderr
    assert f"joint {joint} gear_ratio" in errors[0] and "params.json" in errors[0]
    assert not out.exists()


def test_a_fit_without_motors_says_what_it_assumes(own_arm: OwnArmRun, tmp_path):
    step = sysid("fit", own_arm.urdf, *own_arm.arm.joint_args(), own_arm.path("train.mcap"), "-o",
                 tmp_path / "params.json", "--workers", "1", "--json")
    assert step.rc == 0, step.stderr
    lines = [w for w in step.warnings() if "no motors" in w]
    assert len(lines) == 1, step.stderr
    assert "gear ratio 1" in lines[0] and "no rotor inertia" in lines[0] and "--motors motors.yaml" in lines[0]
    assert json.loads((tmp_path / "params.json").read_text())["drives"]  # limits and friction still recorded


def test_the_exports_load_and_pass_check(own_arm: OwnArmRun):
    """The identified URDF in pinocchio with the identified inertias, the MJCF in MuJoCo; sysid check passes both."""
    import mujoco
    import pinocchio as pin

    from sysid.regressor.identified import IdentifiedModel

    for name in ("check_urdf", "check_mjcf"):
        assert own_arm.steps[name].rc == 0 and own_arm.steps[name].json["physical"], own_arm.steps[name].stderr
    params = IdentifiedModel.load(own_arm.path("params.json"))
    model = pin.buildModelFromUrdf(str(own_arm.path("identified.urdf")))
    # the first joint's link carries no merged locked link on any of the arms: its mass is the identified one
    # (1e-6: the URDF writes 9 significant digits)
    first = model.inertias[model.getJointId(params.joints[0])]
    assert first.mass == pytest.approx(params.value(f"{params.links[0]}.m"), rel=1e-6)
    mj = mujoco.MjModel.from_xml_path(str(own_arm.path("identified.xml")))
    assert mj.nu == 0 or mj.nu >= len(params.joints)
    armature = np.array([mj.dof_armature[mj.jnt_dofadr[mj.joint(j).id]] for j in params.joints])
    np.testing.assert_allclose(armature, params.armature(), rtol=1e-6)  # the rotor inertias reach MuJoCo


def test_the_report_is_right_for_a_robot_without_scenarios(own_arm: OwnArmRun):
    """No scenario sections or 'runs missing' warnings, no pulses in the observer caption, the
    trajectory matched to the recording by sha256, warnings at the top, the folder named in the footer."""
    report = own_arm.steps["report"].json
    assert not [w for w in report["warnings"] if any(k in w for k in ("alpha", "handshake", "hug"))], report
    text = own_arm.path("report.html").read_text(encoding="utf-8")
    for section in ("id='alpha'", "id='handshake'", "id='hug'", "variable admittance"):
        assert section not in text, section
    assert "fig-observer-replay" in report["figures"] and "known torque pulses" not in text
    assert "<td>traj.csv</td><td>train.mcap</td>" in text  # the excitation row names what was recorded from it
    assert text.index("warning(s)</b>" if report["warnings"] else "No warnings.") < text.index("<figure")
    assert f"from {own_arm.folder.resolve()}/." in text


def test_figure_11_draws_only_what_its_panels_say(own_arm: OwnArmRun):
    """Under the default --bounds none the inertial parameters have no bounds: not drawn, and said so."""
    report = own_arm.steps["report"].json
    text = own_arm.path("report.html").read_text(encoding="utf-8")
    if "fig-parameters" in report["figures"]:
        figure = text[text.index("id='fig-parameters'"):]
        caption = figure[figure.index("<figcaption"):figure.index("</figcaption>")]
        assert "parameters bounded on one side only" in caption and "without bounds" in caption
    else:
        assert "fig-parameters" in report["omitted_figures"]


def test_a_scenario_names_its_real_limit(own_arm: OwnArmRun, tmp_path):
    """Scenarios need a robot whose registry entry maps the paper's arm joints; a URDF has none."""
    step = sysid("scenario", "handshake", own_arm.urdf, "--params", own_arm.path("params.json"), "-o",
                 tmp_path / "handshake.mcap")
    errors = [line for line in step.stderr.splitlines() if line.startswith("sysid: error:")]
    assert step.rc == 2 and len(errors) == 1, step.stderr
    assert "registry entry" in errors[0] and "motors file" not in errors[0]
    assert not (tmp_path / "handshake.mcap").exists()


def test_a_payload_fit_takes_the_arms_motors_from_its_params(own_arm: OwnArmRun, tmp_path):
    """Without --motors the payload fit runs on the arm's drives (no 'no motors' warning); a disagreeing
    --motors is refused in one line before anything is read."""
    params = json.loads(own_arm.path("params.json").read_text())
    link, joints = params["links"][-1], own_arm.arm.joint_args()
    log = [own_arm.path("train.mcap"), "--payload", link, "--params", own_arm.path("params.json")]
    step = sysid("fit", own_arm.urdf, *joints, *log, "-o", tmp_path / "with_payload.json", "--json")
    assert step.rc == 0, step.stderr
    assert not [w for w in step.warnings() if "no motors" in w], step.stderr
    motors = yaml.safe_load(own_arm.motors.read_text())
    joint = params["joints"][-1]
    motors["joints"][joint]["rotor_inertia"] *= 2
    (tmp_path / "other.yaml").write_text(yaml.safe_dump(motors))
    step = sysid("fit", own_arm.urdf, "--motors", tmp_path / "other.yaml", *joints, *log, "-o", tmp_path / "no.json")
    errors = [line for line in step.stderr.splitlines() if line.startswith("sysid: error:")]
    assert step.rc == 2 and len(errors) == 1 and f"joint {joint} rotor_inertia" in errors[0], step.stderr
    assert not (tmp_path / "no.json").exists()


def _collision_meshes(urdf: Path) -> int:
    """The ``<collision>`` elements of the user's URDF whose geometry is a mesh."""
    import xml.etree.ElementTree as ET

    return sum(1 for c in ET.parse(urdf).getroot().iter("collision") if c.find("geometry/mesh") is not None)


def test_the_mesh_clearance_is_a_finite_number(own_arm: OwnArmRun):
    """excite checked the arm's mesh collision elements (as hulls): a finite minimum, nothing unchecked, ok only at
    or above the threshold asked for."""
    from tests.collision.mesh_checks import assert_mesh_clearance_finite

    meshes = _collision_meshes(own_arm.urdf)
    assert meshes > 0, "every arm of the tier has mesh collision elements"
    assert own_arm.steps["excite"].rc in (0, 3), own_arm.steps["excite"].stderr  # 3: a clearance missed, said so
    assert_mesh_clearance_finite(own_arm.steps["excite"].json, mesh_elements=meshes)


def test_the_exports_load_with_the_arms_meshes(own_arm: OwnArmRun):
    """The identified URDF and MJCF, written beside the copied URDF, load in MuJoCo with every collision mesh."""
    from tests.collision.mesh_checks import assert_exports_load

    assert_exports_load([own_arm.path("identified.urdf"), own_arm.path("identified.xml")],
                        _collision_meshes(own_arm.urdf))


def test_a_current_logged_in_ma_is_refused(own_arm: OwnArmRun, tmp_path):
    """A log whose current column holds mA, read without --current-unit mA: import and fit refuse it in one line
    naming the column and the unit, and write nothing."""
    from tests.foreign.checks_plausibility import check_ma_log_refused

    line = check_ma_log_refused(own_arm.urdf, own_arm.motors, tmp_path, joints=own_arm.arm.joints)
    assert "mA" in line
