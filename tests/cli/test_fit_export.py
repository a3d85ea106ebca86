"""`sysid fit` and `sysid export` from the command line (cli/fit_cmds.py)."""

from __future__ import annotations

import json
import numpy as np
import pytest

from sysid.dataset import write_dataset
from sysid.model import load_robot
from sysid.regressor import Regressor

from tests.helpers import assert_one_line_error, consistent_truth, run_cli, run_main, synthetic_dataset


@pytest.fixture(scope="module")
def recordings(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fit")
    robot = load_robot("ever6")
    truth = consistent_truth(Regressor(robot), seed=31)
    write_dataset(synthetic_dataset(robot, truth, seconds=30.0, seed=32), folder / "train.mcap")
    write_dataset(synthetic_dataset(robot, truth, seconds=20.0, seed=33), folder / "val.mcap")
    return folder, robot, truth


def write_foreign_bag(path, joints, nan_at: int, samples: int = 400):
    """A ROS 2 MCAP file with the project's topics written by mcap_ros2, with a NaN position."""
    from mcap_ros2.writer import Writer

    from sysid.dataset.ros2_schemas import JOINT_STATE, JOINT_STATE_MSGDEF

    with open(path, "wb") as stream:
        writer = Writer(stream)
        schema = writer.register_msgdef(JOINT_STATE, JOINT_STATE_MSGDEF)
        for k in range(samples):
            ns = k * 10_000_000
            position = [0.1 * np.sin(0.01 * k)] * len(joints)
            if k == nan_at:
                position[0] = float("nan")
            stamp = {"sec": ns // 10**9, "nanosec": ns % 10**9}
            for topic, effort in (("/joint_states", [0.5] * len(joints)), ("/motor_current", [0.1] * len(joints))):
                msg = {"header": {"stamp": stamp, "frame_id": ""}, "name": list(joints),
                       "position": position if topic == "/joint_states" else [],
                       "velocity": [0.0] * len(joints) if topic == "/joint_states" else [], "effort": effort}
                writer.write_message(topic, schema, msg, log_time=ns, publish_time=ns)
        writer.finish()


def test_fit_json_summary_and_export(recordings, tmp_path):
    folder, _, _ = recordings
    out = tmp_path / "params.json"
    # the console script's own process: stdout holds the JSON alone, though qpOASES prints a banner
    # the first time it solves in a process (in-process runs see it through casadi's Python stdout)
    result = run_cli("fit", "ever6", str(folder / "train.mcap"), "--validate", str(folder / "val.mcap"),
                     "-o", str(out), "--json")
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    assert summary["n_base"] == 46 and summary["validation"][0]["rmse_total"] < 0.06  # noise is 0.05 N·m
    params = json.loads(out.read_text())
    assert params["fit"]["validation"][0]["rmse_total"] == summary["validation"][0]["rmse_total"]
    assert set(params["fit"]["train"]["rmse_per_joint"]) == set(params["joints"])
    for fmt in ("yaml", "urdf"):
        exported = tmp_path / f"out.{fmt}"
        result = run_main("export", str(out), "--format", fmt, "-o", str(exported))
        if fmt == "urdf" and not params["fit"]["physically_consistent"]:  # refused in one line, nothing written
            assert_one_line_error(result, "--consistency lmi")
            assert not exported.exists()
            continue
        assert result.returncode == 0, result.stderr
        assert exported.stat().st_size > 0


def test_fit_accepts_a_directory(recordings, tmp_path):
    folder, _, _ = recordings
    result = run_main("fit", "ever6", str(folder), "-o", str(tmp_path / "p.json"), "--json", "--solver", "daqp",
                      "--weighting", "wls")
    assert result.returncode == 0, result.stderr
    assert json.loads((tmp_path / "p.json").read_text())["fit"]["n_datasets"] == 2


def test_bad_inputs_leave_no_params_file(recordings, tmp_path, capsys):
    folder, robot, truth = recordings
    out = tmp_path / "params.json"
    from sysid_cli.app import main

    # a bad --delay: refused before anything is read, in one line
    assert main(["fit", "ever6", str(folder / "train.mcap"), "--delay", "soon", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert not out.exists() and err.count("\n") == 1 and err.startswith("sysid: error: --delay soon")
    # joints that do not match the robot
    train = str(folder / "train.mcap")
    assert_one_line_error(run_main("fit", "ever6", train, "--joints", "r_joint3", "-o", str(out)),
                          "r_joint3", "not in the dataset")
    # fewer samples than base parameters
    from sysid.signals import Preprocessing

    trim = Preprocessing.default_for(0.01).trim_samples(0.01)
    seconds = (2 * trim + 7) * 0.01  # 7 kept samples x 6 joints = 42 equations < 46 base parameters
    write_dataset(synthetic_dataset(robot, truth, seconds=seconds, seed=1), tmp_path / "short.mcap")
    assert_one_line_error(run_main("fit", "ever6", str(tmp_path / "short.mcap"), "-o", str(out)),
                          "base parameters")
    # NaN in a file written by another tool (mcap_ros2's writer, which does not validate)
    write_foreign_bag(tmp_path / "nan.mcap", robot.joints, nan_at=100)
    assert_one_line_error(run_main("fit", "ever6", str(tmp_path / "nan.mcap"), "-o", str(out)), "nan.mcap")
    # contradictory bounds
    bounds = tmp_path / "bounds.yaml"
    bounds.write_text("r_link1.m: [2.0, 1.0]\n")
    assert_one_line_error(run_main("fit", "ever6", train, "--bounds", str(bounds), "-o", str(out)),
                          "contradictory bounds", "r_link1.m")
    assert_one_line_error(run_main("fit", "ever6", str(tmp_path / "missing.mcap"), "-o", str(out)),
                          "missing.mcap")
    assert not out.exists()
    assert not list(tmp_path.glob(".params.json*"))  # no temporary left behind either
