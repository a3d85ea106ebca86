"""Motors YAML parsing and drive validation (sysid.model.drives, sysid.model.motors_yaml)."""

from __future__ import annotations

import math

import pytest

from sysid.errors import MotorSpecError, SysidError
from sysid.model import MotorSpec, load_robot, parse_motors, robot_from_urdf
from sysid.model.urdf import parse_urdf

from tests.helpers import random_chain_urdf


@pytest.fixture()
def chain():
    text = random_chain_urdf(3, seed=1)
    _, joints = parse_urdf(text)
    return text, joints


def test_motor_spec_derived_values():
    m = MotorSpec(gear_ratio=100, torque_constant=0.0369, rotor_inertia=1.8e-5, current_limit=8.0, joint="j")
    assert m.torque_per_amp == pytest.approx(3.69)
    assert m.armature == pytest.approx(0.18)
    assert m.torque_limit == pytest.approx(29.52)
    assert float(m.torque_from_current(2.0)) == pytest.approx(7.38)  # eq. 6: N*K*I
    assert float(m.current_from_torque(m.torque_from_current(1.234))) == pytest.approx(1.234)


@pytest.mark.parametrize("field,value", [("gear_ratio", 0), ("gear_ratio", -100), ("torque_constant", 0.0),
                                         ("torque_constant", -0.1), ("torque_constant", math.nan)])
def test_non_positive_gear_or_constant_is_refused(chain, field, value):
    text, joints = chain
    entry = {"gear_ratio": 100, "torque_constant": 0.05, field: value}
    with pytest.raises(MotorSpecError, match=field):
        parse_motors({"joints": {"j1": entry}}, joints, where="m.yaml")


def test_unknown_joint_is_named(chain):
    _, joints = chain
    with pytest.raises(MotorSpecError, match=r"m\.yaml.*'j9'.*not movable joints"):
        parse_motors({"joints": {"j9": {"gear_ratio": 100, "torque_constant": 0.05}}}, joints, where="m.yaml")


def test_unknown_key_is_named(chain):
    _, joints = chain
    with pytest.raises(MotorSpecError, match="gear_ration"):
        parse_motors({"joints": {"j1": {"gear_ration": 100}}}, joints)


def test_limits_merge_urdf_yaml_and_current_limit(chain):
    _, joints = chain
    drives = parse_motors({
        "defaults": {"gear_ratio": 50, "torque_constant": 0.1, "current_limit": 4.0},
        "joints": {"j2": {"limits": {"lower_deg": -90, "upper_deg": 45, "acceleration": 12.0, "torque": 300}}},
    }, joints)
    lim = drives["j2"].limits
    assert lim.lower == pytest.approx(math.radians(-90)) and lim.upper == pytest.approx(math.radians(45))
    assert lim.acceleration == 12.0
    assert lim.torque == pytest.approx(20.0)  # min(300 yaml, 100 URDF effort, 50*0.1*4 = 20 current limit)
    assert drives["j1"].limits.lower == pytest.approx(-2.5)  # URDF limit kept where the YAML is silent
    assert math.isinf(drives["j1"].limits.acceleration)


def test_missing_and_malformed_files(tmp_path, chain):
    text, _ = chain
    urdf = tmp_path / "r.urdf"
    urdf.write_text(text)
    with pytest.raises(MotorSpecError, match="not found"):
        robot_from_urdf(urdf, tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("joints: [unclosed\n")
    with pytest.raises(MotorSpecError, match="invalid YAML at line"):
        robot_from_urdf(urdf, bad)


def test_bundled_robot_accepts_replacement_motors(tmp_path):
    motors = tmp_path / "m.yaml"
    motors.write_text("defaults: {gear_ratio: 50, torque_constant: 0.02}\n")
    robot = load_robot("ever6", motors=motors)
    assert all(m.gear_ratio == 50 for m in robot.motors)
    assert isinstance(MotorSpecError("x"), SysidError) and isinstance(MotorSpecError("x"), ValueError)
