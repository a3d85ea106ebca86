"""A trajectory for ROS 2: a FollowJointTrajectory goal, a JointTrajectory in MCAP, a controller snippet.

``sysid excite ROBOT -o traj.csv --format ros2`` writes beside ``traj.csv``:

- ``traj.goal.yaml``: a ``control_msgs/action/FollowJointTrajectory`` goal in the YAML that
  ``ros2 action send_goal`` takes: joint names, points with positions, velocities and
  accelerations [rad, rad/s, rad/s²] and ``time_from_start``; floats written exactly (repr).
  A command-line argument is at most 128 KiB on Linux, so the goal keeps every k-th knot
  (the smallest k under :data:`GOAL_BYTES`, the last knot always): the controller's quintic
  splines through position, velocity and acceleration follow the series between them;
- ``traj.ros2.mcap``: every knot as one ``trajectory_msgs/msg/JointTrajectory`` on
  ``/joint_trajectory_controller/joint_trajectory`` (ROS 2 profile, CDR; ``ros2 bag play``
  publishes it, rosbags and Foxglove read it);
- ``traj.controller.yaml``: a ``joint_trajectory_controller`` parameter snippet for
  ``ros2_control`` (position command, spline interpolation, tolerances).

Everything is written to temporary files and renamed.
"""

from __future__ import annotations

import os
import struct
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sysid.atomic import atomic_write
from sysid.errors import InputError

__all__ = ["JOINT_TRAJECTORY", "JOINT_TRAJECTORY_MSGDEF", "TRAJECTORY_TOPIC", "GOAL_BYTES", "Ros2Files",
           "write_ros2_trajectory", "encode_joint_trajectory", "goal_yaml"]

JOINT_TRAJECTORY = "trajectory_msgs/msg/JointTrajectory"
TRAJECTORY_TOPIC = "/joint_trajectory_controller/joint_trajectory"
#: Largest goal YAML [bytes]: under Linux's 128 KiB limit of one command-line argument.
GOAL_BYTES = 120_000
_SEP = "=" * 80
JOINT_TRAJECTORY_MSGDEF = f"""\
std_msgs/Header header
string[] joint_names
JointTrajectoryPoint[] points

{_SEP}
MSG: trajectory_msgs/JointTrajectoryPoint
float64[] positions
float64[] velocities
float64[] accelerations
float64[] effort
builtin_interfaces/Duration time_from_start

{_SEP}
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id

{_SEP}
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec

{_SEP}
MSG: builtin_interfaces/Duration
int32 sec
uint32 nanosec
"""


@dataclass(frozen=True)
class Ros2Files:
    """What was written.

    Attributes:
        goal: the goal YAML. mcap: the JointTrajectory MCAP. controller: the parameter snippet.
        goal_stride: the goal keeps every ``goal_stride``-th knot. goal_points: its points.
    """

    goal: Path
    mcap: Path
    controller: Path
    goal_stride: int
    goal_points: int


class _Cdr:
    """Little-endian CDR with alignment counted from the end of the 4-byte encapsulation header."""

    def __init__(self) -> None:
        self.buf = bytearray(b"\x00\x01\x00\x00")

    def _align(self, n: int) -> None:
        self.buf += b"\x00" * (-(len(self.buf) - 4) % n)

    def u32(self, v: int) -> None:
        self._align(4)
        self.buf += struct.pack("<I", v)

    def i32(self, v: int) -> None:
        self._align(4)
        self.buf += struct.pack("<i", v)

    def string(self, s: str) -> None:
        data = s.encode() + b"\x00"
        self.u32(len(data))
        self.buf += data

    def doubles(self, values: np.ndarray) -> None:
        self.u32(len(values))
        if len(values):
            self._align(8)
            self.buf += np.asarray(values, dtype="<f8").tobytes()


def _split(t: float) -> tuple[int, int]:
    ns = int(round(t * 1e9))
    return ns // 1_000_000_000, ns % 1_000_000_000


def encode_joint_trajectory(names: Sequence[str], t: np.ndarray, q: np.ndarray, dq: np.ndarray,
                            ddq: np.ndarray) -> bytes:
    """CDR bytes of one JointTrajectory (stamp 0: start on receipt) with a point per row."""
    w = _Cdr()
    w.i32(0)
    w.u32(0)
    w.string("")
    w.u32(len(names))
    for name in names:
        w.string(name)
    w.u32(len(t))
    empty = np.zeros(0)
    for k in range(len(t)):
        w.doubles(q[k])
        w.doubles(dq[k])
        w.doubles(ddq[k])
        w.doubles(empty)
        sec, nsec = _split(float(t[k]))
        w.i32(sec)
        w.u32(nsec)
    return bytes(w.buf)


def _stamp(t: float) -> str:
    sec, nsec = _split(t)
    return f"{{sec: {sec}, nanosec: {nsec}}}"


def _row(values: np.ndarray) -> str:
    return "[" + ", ".join(repr(float(v)) for v in values) + "]"


def goal_yaml(names: Sequence[str], t: np.ndarray, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray,
              goal_time: float = 0.5) -> str:
    """The FollowJointTrajectory goal of these points (``time_from_start`` = t - t[0])."""
    lines = ["# control_msgs/action/FollowJointTrajectory goal, written by sysid excite --format ros2",
             "trajectory:", f"  joint_names: [{', '.join(names)}]", "  points:"]
    for k in range(len(t)):
        lines += [f"  - positions: {_row(q[k])}", f"    velocities: {_row(dq[k])}",
                  f"    accelerations: {_row(ddq[k])}", f"    time_from_start: {_stamp(float(t[k] - t[0]))}"]
    lines.append(f"goal_time_tolerance: {_stamp(goal_time)}")
    return "\n".join(lines) + "\n"


def _controller_yaml(names: Sequence[str], rate: float) -> str:
    joints = "\n".join(f"      {j}: {{trajectory: 0.05, goal: 0.01}}  # [rad]" for j in names)
    return f"""\
# joint_trajectory_controller parameters for the excitation (ros2_control); merge into your controllers.yaml.
controller_manager:
  ros__parameters:
    update_rate: {max(int(round(rate)), 1)}  # [Hz], the trajectory's knot rate or faster
    joint_trajectory_controller:
      type: joint_trajectory_controller/JointTrajectoryController
    joint_state_broadcaster:
      type: joint_state_broadcaster/JointStateBroadcaster

joint_trajectory_controller:
  ros__parameters:
    joints: [{', '.join(names)}]
    command_interfaces: [position]
    state_interfaces: [position, velocity]
    interpolation_method: splines
    allow_nonzero_velocity_at_trajectory_end: false
    constraints:
      stopped_velocity_tolerance: 0.01  # [rad/s]
      goal_time: 0.5  # [s]
{joints}
"""


def _stride(names: Sequence[str], t: np.ndarray, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> int:
    probe = len(goal_yaml(names, t[:10], q[:10], dq[:10], ddq[:10])) / max(min(len(t), 10), 1)
    return max(1, int(np.ceil(probe * len(t) / (GOAL_BYTES - 200))))


def write_ros2_trajectory(stem: str | os.PathLike[str], names: Sequence[str], t: np.ndarray, q: np.ndarray,
                          dq: np.ndarray, ddq: np.ndarray) -> Ros2Files:
    """Write ``STEM.goal.yaml``, ``STEM.ros2.mcap`` and ``STEM.controller.yaml``.

    Args:
        stem: path without suffix (``traj`` for ``traj.csv``).
        names: n joint names.
        t: (N,) knot times [s]; q, dq, ddq: (N, n) [rad, rad/s, rad/s²].

    Raises:
        InputError: arrays of mismatched shapes or non-increasing times.
    """
    from mcap.writer import Writer

    t = np.asarray(t, dtype=float)
    q, dq, ddq = (np.asarray(a, dtype=float) for a in (q, dq, ddq))
    if q.shape != (len(t), len(names)) or dq.shape != q.shape or ddq.shape != q.shape or len(t) < 2 or \
            (np.diff(t) <= 0).any():
        raise InputError(f"ROS 2 trajectory: expected increasing t (N,) and q, dq, ddq (N, {len(names)}), got "
                         f"{t.shape}, {q.shape}")
    stem = Path(stem)
    paths = [stem.with_name(stem.name + s) for s in (".goal.yaml", ".ros2.mcap", ".controller.yaml")]
    stride = _stride(names, t, q, dq, ddq)
    keep = np.unique(np.append(np.arange(0, len(t), stride), len(t) - 1))
    with atomic_write(paths[0], "w") as out:
        out.write(goal_yaml(names, t[keep], q[keep], dq[keep], ddq[keep]))
    with atomic_write(paths[1], "wb") as out:
        writer = Writer(out)
        writer.start(profile="ros2", library="sysid")
        schema = writer.register_schema(JOINT_TRAJECTORY, "ros2msg", JOINT_TRAJECTORY_MSGDEF.encode())
        channel = writer.register_channel(TRAJECTORY_TOPIC, "cdr", schema, {"offered_qos_profiles": ""})
        writer.add_message(channel, log_time=0, publish_time=0, data=encode_joint_trajectory(names, t - t[0], q, dq,
                                                                                             ddq))
        writer.finish()
    rate = (len(t) - 1) / (t[-1] - t[0])
    with atomic_write(paths[2], "w") as out:
        out.write(_controller_yaml(names, rate))
    return Ros2Files(paths[0], paths[1], paths[2], stride, len(keep))
