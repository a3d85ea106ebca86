"""``sysid fit --drive-gains global`` and the motors YAML it writes (issue 18)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sysid.estimation.drive_gains import DriveGains, JointGain, motors_yaml_text
from sysid.model import load_robot
from sysid.model.bundled import robot_dir

from tests.helpers import assert_one_line_error, run_cli, run_main


def test_motors_yaml_keeps_anchored_joints_apart(tmp_path):
    """ever6's motors file shares one entry between joints through YAML anchors; only the fitted joint changes."""
    import yaml

    source = robot_dir("ever6") / "motors.yaml"
    gains = DriveGains("global", (JointGain("l_joint1", 4.0, 0.01, 3.69, 100.0),
                                  JointGain("l_joint2", None, None, 3.69, 100.0, refused="not loaded")), 1)
    path = tmp_path / "motors.yaml"
    path.write_text(motors_yaml_text(gains, yaml.safe_load(source.read_text())))
    robot = load_robot(str(robot_dir("ever6") / "ever6.urdf"), motors=str(path))
    nk = dict(zip(robot.joints, robot.torque_per_amp()))
    assert nk["l_joint1"] == pytest.approx(4.0, rel=1e-12)  # written K times the file's N
    assert nk["l_joint2"] == pytest.approx(3.69, rel=1e-12) and nk["r_joint1"] == pytest.approx(3.69, rel=1e-12)


def test_drive_gains_needs_known_payload(tmp_path):
    out = str(tmp_path / "o.json")
    result = run_main("fit", "ever6", str(tmp_path / "x.mcap"), "--drive-gains", "global", "-o", out)
    assert_one_line_error(result, "--known-payload")
    result = run_main("fit", "ever6", str(tmp_path / "x.mcap"), "--drive-gains", "magic", "-o", out)
    assert_one_line_error(result, "--drive-gains")


@pytest.mark.slow
def test_drive_gains_cli_flow(tmp_path):
    joints = "l_joint1,l_joint2,l_joint4"
    load = "1@l_link4:0.05,0,0.05"

    def ok(*args):
        result = run_cli(*args)
        assert result.returncode == 0, result.stderr
        return result

    ok("excite", "ever6", "--preset", "random", "--periods", "3", "--seed", "2", "--joints", joints,
       "-o", str(tmp_path / "g.csv"))
    common = ("--joints", joints, "-q", "--rate", "1000", "--true-gains", "0.15", "--truth-seed", "7")
    ok("record", "ever6", str(tmp_path / "g.csv"), "-o", str(tmp_path / "u.mcap"), "--seed", "1", *common)
    ok("record", "ever6", str(tmp_path / "g.csv"), "-o", str(tmp_path / "l.mcap"), "--seed", "2", "--payload", load,
       *common)
    ok("fit", "ever6", str(tmp_path / "u.mcap"), "--joints", joints, "--drive-gains", "global", "--loaded",
       str(tmp_path / "l.mcap"), "--known-payload", load, "-o", str(tmp_path / "p.json"), "--motors-out",
       str(tmp_path / "m.yaml"), "--json")
    params = json.loads((tmp_path / "p.json").read_text())
    from sysid.dataset import read_dataset

    truth = read_dataset(tmp_path / "l.mcap").metadata["truth"]["torque_constant_true"]
    for joint in joints.split(","):
        ident = params["motors"][joint]["identified"]
        assert abs(ident["torque_constant"] / truth[joint] - 1) < 0.01  # the 1 % bar
        assert abs(ident["torque_constant"] - truth[joint]) < 3 * ident["torque_constant_std"]
    robot = load_robot(str(robot_dir("ever6") / "ever6.urdf"), motors=str(tmp_path / "m.yaml"),
                       joints=joints.split(","))
    np.testing.assert_allclose(robot.torque_per_amp(),
                               [params["motors"][j]["identified"]["torque_per_amp"] for j in joints.split(",")],
                               rtol=1e-12)
