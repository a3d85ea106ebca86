"""Motors YAML parsing and drive validation (sysid.model.drives, sysid.model.motors_yaml)."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sysid.errors import JointMismatchError, MotorSpecError, SysidError
from sysid.model import MotorSpec, load_robot, parse_motors, robot_from_urdf
from sysid.model.drives import current_from_torque, torque_from_current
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
    assert float(torque_from_current(2.0, m.torque_per_amp)) == pytest.approx(7.38)  # eq. 6: N*K*I
    assert m.torque_limit == float(torque_from_current(m.current_limit, m.torque_per_amp))  # the same function


def test_torque_from_current_is_eq6_per_joint(ever6):
    current = np.array([[1.0, -2.0, 0.5, 0.0, 3.0, -1.0]])
    nk = np.array([m.gear_ratio * m.torque_constant for m in ever6.motors])
    np.testing.assert_array_equal(torque_from_current(current, ever6.torque_per_amp()), current * nk)
    assert nk[0] == pytest.approx(100 * 0.0369)  # EveR6 joint 1: N = 100, K = 0.0369 N·m/A
    with pytest.raises(JointMismatchError, match="3 columns for 6 joints"):
        torque_from_current(np.zeros((2, 3)), ever6.torque_per_amp())
    with pytest.raises(JointMismatchError):
        current_from_torque(np.zeros(5), ever6.torque_per_amp())


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(-50.0, 50.0), min_size=1, max_size=7), st.floats(1.0, 500.0), st.floats(1e-3, 1.0))
def test_current_from_torque_inverts_eq6(current, gear, k):
    nk = np.full(len(current), gear * k)
    back = current_from_torque(torque_from_current(current, nk), nk)
    np.testing.assert_allclose(back, current, rtol=1e-15, atol=1e-12)  # one multiply and one divide: ~1 ulp each


_GAIN_NAMES = {"torque_per_amp", "_true_torque_per_amp", "nk", "per_amp"}
_SIGNAL_WORDS = ("current", "tau", "torque")


def _mentions(node: ast.AST) -> tuple[bool, bool]:
    """(mentions an N·K gain, mentions a current or torque signal) anywhere inside an expression."""
    gain = signal = False
    for sub in ast.walk(node):
        name = sub.id if isinstance(sub, ast.Name) else sub.attr if isinstance(sub, ast.Attribute) else None
        if name is None:
            continue
        if name in _GAIN_NAMES:
            gain = True
        elif any(w in name.lower() for w in _SIGNAL_WORDS):
            signal = True
    return gain, signal


def test_eq6_is_computed_only_in_sysid_model_drives():
    """A product or quotient of a current/torque with an N·K gain anywhere else is eq. 6 done inline."""
    root = Path(__file__).resolve().parents[2] / "sysid"
    inline = []
    for path in sorted(root.rglob("*.py")):
        if path == root / "model" / "drives.py":
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.BinOp) and isinstance(node.op, (ast.Mult, ast.Div)):
                (g1, s1), (g2, s2) = _mentions(node.left), _mentions(node.right)
                if (g1 and s2 and not g2) or (g2 and s1 and not g1):
                    inline.append(f"sysid/{path.relative_to(root).as_posix()}:{node.lineno}")
    assert not inline, f"eq. 6 inline (call sysid.model.drives.torque_from_current / current_from_torque): {inline}"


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


def test_load_coulomb_is_the_nominal_of_the_load_term(chain):
    """The motors file's friction.load_coulomb is fl's nominal (0 when absent); negative is refused."""
    from sysid.regressor import FrictionModel, Regressor

    text, joints = chain
    robot = robot_from_urdf(text, {"joints": {"j2": {"friction": {"coulomb": 0.5, "load_coulomb": 0.02}}}})
    reg = Regressor(robot, FrictionModel.uniform(robot.joints, ("fc", "fl")))
    nominal = dict(zip(reg.names, reg.nominal()))
    assert nominal["j2.fl"] == 0.02 and nominal["j1.fl"] == 0.0 and nominal["j2.fc"] == 0.5
    with pytest.raises(MotorSpecError, match="load_coulomb"):
        parse_motors({"joints": {"j1": {"friction": {"load_coulomb": -0.1}}}}, joints, where="m.yaml")
