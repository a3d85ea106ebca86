"""`sysid excite --format ros2`: the CSV plus the goal, the JointTrajectory MCAP and the controller snippet."""

from __future__ import annotations

import json

import numpy as np
import yaml

import pytest

from sysid.model.trajectory import as_trajectory
from tests.helpers import assert_one_line_error, run_cli


@pytest.mark.slow  # a CLI subprocess designing the paper preset (~3 s); the files' content: tests/dataset
def test_ros2_format_writes_a_goal_matching_the_csv(tmp_path):
    out = tmp_path / "traj.csv"
    result = run_cli("excite", "ever6", "--preset", "paper", "-o", str(out), "--format", "ros2", "--json")
    assert result.returncode == 0, result.stderr
    ros2 = json.loads(result.stdout)["ros2"]
    assert ros2["goal"].endswith("traj.goal.yaml") and ros2["mcap"].endswith("traj.ros2.mcap")
    assert (tmp_path / "traj.controller.yaml").is_file()
    traj = as_trajectory(out)
    points = yaml.safe_load((tmp_path / "traj.goal.yaml").read_text())["trajectory"]["points"]
    k = np.unique(np.append(np.arange(0, len(traj.t), ros2["goal_stride"]), len(traj.t) - 1))
    assert len(points) == len(k) == ros2["goal_points"]
    for key, values in (("positions", traj.q), ("velocities", traj.dq), ("accelerations", traj.ddq)):
        assert np.abs(np.array([p[key] for p in points]) - values[k]).max() <= 1e-9, key  # the bar


@pytest.mark.slow  # a CLI subprocess
def test_unknown_format_is_refused(tmp_path):
    assert_one_line_error(run_cli("excite", "ever6", "-o", str(tmp_path / "t.csv"), "--format", "urdf"),
                          "'urdf' is not one of 'csv', 'ros2'")  # click's choice check: one line, exit 2
    assert not list(tmp_path.iterdir())
