"""The ROS 2 files of a trajectory: the FollowJointTrajectory goal YAML is exact at its points; the
JointTrajectory MCAP decodes with rosbags; the controller snippet names the joints."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from sysid.dataset.ros2_trajectory import GOAL_BYTES, TRAJECTORY_TOPIC, write_ros2_trajectory
from sysid.errors import InputError

NAMES = ("j1", "j2", "j3")


def _trajectory(n_knots: int):
    t = np.linspace(0.0, (n_knots - 1) * 0.01, n_knots)
    w = 2 * np.pi * np.array([0.3, 0.7, 1.1])
    q = 0.4 * np.sin(np.outer(t, w)) + np.array([0.1, -0.2, 0.3])
    return t, q, 0.4 * w * np.cos(np.outer(t, w)), -0.4 * w**2 * np.sin(np.outer(t, w))


def test_goal_yaml_holds_the_trajectory_at_its_points(tmp_path):
    t, q, dq, ddq = _trajectory(2401)  # 24 s at 100 Hz, as sysid excite writes
    files = write_ros2_trajectory(tmp_path / "traj", NAMES, t, q, dq, ddq)
    text = files.goal.read_text()
    assert len(text.encode()) <= GOAL_BYTES  # fits in one command-line argument (Linux: 128 KiB)
    goal = yaml.safe_load(text)
    assert goal["trajectory"]["joint_names"] == list(NAMES)
    points = goal["trajectory"]["points"]
    k = np.append(np.arange(0, len(t), files.goal_stride), len(t) - 1)
    k = np.unique(k)
    assert len(points) == files.goal_points == len(k) and files.goal_stride > 1
    times = np.array([p["time_from_start"]["sec"] + 1e-9 * p["time_from_start"]["nanosec"] for p in points])
    assert np.abs(times - t[k]).max() <= 1e-9  # the bar (stamps are whole nanoseconds)
    for key, values in (("positions", q), ("velocities", dq), ("accelerations", ddq)):
        got = np.array([p[key] for p in points])
        assert np.abs(got - values[k]).max() <= 1e-9, key  # repr floats: in fact exact
    assert points[-1]["positions"] == q[-1].tolist()  # the last knot is always sent


def test_joint_trajectory_mcap_decodes_with_rosbags(tmp_path):
    from rosbags.highlevel import AnyReader

    t, q, dq, ddq = _trajectory(301)
    files = write_ros2_trajectory(tmp_path / "traj", NAMES, t, q, dq, ddq)
    with AnyReader([Path(files.mcap)]) as reader:
        messages = [(c, reader.deserialize(raw, c.msgtype)) for c, _, raw in reader.messages()]
    assert len(messages) == 1
    conn, msg = messages[0]
    assert conn.topic == TRAJECTORY_TOPIC and conn.msgtype == "trajectory_msgs/msg/JointTrajectory"
    assert list(msg.joint_names) == list(NAMES) and len(msg.points) == len(t)
    got = np.array([p.positions for p in msg.points])
    assert np.array_equal(got, q)  # float64 on the wire: bit for bit
    assert np.array_equal(np.array([p.accelerations for p in msg.points]), ddq)
    stamps = np.array([p.time_from_start.sec + 1e-9 * p.time_from_start.nanosec for p in msg.points])
    assert np.abs(stamps - t).max() <= 1e-9


def test_controller_snippet_is_yaml_with_the_joints(tmp_path):
    t, q, dq, ddq = _trajectory(101)
    files = write_ros2_trajectory(tmp_path / "traj", NAMES, t, q, dq, ddq)
    params = yaml.safe_load(files.controller.read_text())
    jtc = params["joint_trajectory_controller"]["ros__parameters"]
    assert jtc["joints"] == list(NAMES) and jtc["command_interfaces"] == ["position"]
    assert params["controller_manager"]["ros__parameters"]["update_rate"] == 100
    assert set(jtc["constraints"]) >= set(NAMES)


def test_mismatched_arrays_are_refused(tmp_path):
    t, q, dq, ddq = _trajectory(11)
    with pytest.raises(InputError, match="expected increasing t"):
        write_ros2_trajectory(tmp_path / "traj", NAMES, t, q[:, :2], dq, ddq)
    assert not list(tmp_path.iterdir())
