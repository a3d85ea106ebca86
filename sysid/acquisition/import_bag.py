"""Importing a ROS 2 bag (MCAP) of ``sensor_msgs/msg/JointState``: topics, units, eq. 6.

The positions (and velocities, when the messages carry them) come from ``--topic``
(default ``/joint_states``), in rad and rad/s as ROS specifies. The drive signal comes from
the effort field, of that topic (``--current-from effort``) or of another JointState topic
whose effort carries the motor currents (``--current-from /motor_currents``); ``--effort-unit``
says what that effort holds: ``A`` or ``mA`` (current, then τ = N·K·I) or ``Nm`` (joint torque,
then I = τ/(N·K)). There is no default unit: a JointState effort is N·m by convention, but
many drivers put a current there, and a wrong guess scales every torque by N·K.

Sample times are the header stamps (``--stamp header``, default) or the bag's log (receive)
times (``--stamp log``); when every header stamp of a topic is zero the log times are used
and a note says so. Messages are taken in log-time order, as ``ros2 bag play`` sends them.
Two topics are resampled onto one grid, set by the position topic.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import numpy as np

from sysid.acquisition.import_common import (
    CURRENT_SCALE,
    ImportOptions,
    ImportResult,
    build_dataset,
    match_joints,
    source_digest,
)
from sysid.acquisition.resample import Stream, resample_streams
from sysid.errors import DatasetError, InputError, JointMismatchError, UnitError
from sysid.model.robot import RobotSpec

if TYPE_CHECKING:
    from sysid.dataset.ros2_bag import BagTopic

__all__ = ["BagOptions", "import_bag"]

EffortUnit = Literal["A", "mA", "Nm"]


@dataclass(frozen=True)
class BagOptions:
    """How to read a ROS 2 bag.

    Attributes:
        effort_unit: what the effort used as drive signal holds: ``A``, ``mA`` or ``Nm``.
        topic: the JointState topic with the positions.
        current_from: ``effort`` (the effort of ``topic``) or another JointState topic.
        stamp: ``header`` (message header stamps) or ``log`` (bag log times).
    """

    effort_unit: EffortUnit
    topic: str = "/joint_states"
    current_from: str = "effort"
    stamp: Literal["header", "log"] = "header"

    def __post_init__(self) -> None:
        if self.effort_unit not in ("A", "mA", "Nm"):
            raise UnitError(f"--effort-unit: expected 'A', 'mA' (current) or 'Nm' (torque), got {self.effort_unit!r}")
        if not self.topic.startswith("/"):
            raise InputError(f"--topic {self.topic!r}: expected a topic name such as /joint_states")
        if self.current_from != "effort" and not self.current_from.startswith("/"):
            raise InputError(
                f"--current-from {self.current_from!r}: expected 'effort' or a topic such as /motor_current"
            )
        if self.stamp not in ("header", "log"):
            raise InputError(f"--stamp: expected 'header' or 'log', got {self.stamp!r}")


def _times(msgs: BagTopic, stamp: str, notes: list[str], where: str) -> tuple[np.ndarray, str]:
    """Sample times [ns] of a topic and which clock they come from."""
    if stamp == "log":
        return msgs.log_ns, "log time"
    if not msgs.stamp_ns.any():
        notes.append(f"{where}: every header stamp is zero; used the bag log times")
        return msgs.log_ns, "log time (header stamps are zero)"
    return msgs.stamp_ns, "header stamp"


def _columns(msgs: BagTopic, wanted: tuple[str, ...], where: str) -> list[int]:
    missing = [n for n in wanted if n not in msgs.names]
    if missing:
        raise JointMismatchError(f"{where}: the messages lack joint(s) {missing} (they name {list(msgs.names)}); "
                                 "give a current topic with every joint of the position topic")
    return [msgs.names.index(n) for n in wanted]


def import_bag(
    path: str | os.PathLike[str],
    robot: RobotSpec,
    bag: BagOptions,
    options: ImportOptions | None = None,
) -> ImportResult:
    """Import a ROS 2 bag (directory or ``.mcap``) of JointState messages into a dataset.

    Args:
        path: the bag directory or ``.mcap`` file (never modified).
        robot: the robot; its identified joints must all be on the position topic.
        bag: topics, effort unit and clock.
        options: joint renaming, ``strict`` and cleaning options.

    Returns:
        The dataset (t (M,) [s] from 0; q (M, n) [rad], dq [rad/s], current [A],
        tau [N·m]; joints in ``robot.joints`` order), notes and the summary line.

    Raises:
        DatasetError: bad or truncated bag, absent or empty topics, missing fields,
            non-finite values, time going backwards, gaps over ``max_gap_s`` (the message
            names the file, topic and message).
        JointMismatchError: joints missing (or unknown with ``strict``).
        InputError: bad options, or a joint without a motor spec.
    """
    from sysid.dataset.ros2_bag import read_joint_state_topics  # mcap: only when a bag is read

    path = Path(path)
    options = options or ImportOptions()
    separate = bag.current_from not in ("effort", bag.topic)
    topics = [bag.topic] + ([bag.current_from] if separate else [])
    contents = read_joint_state_topics(path, topics)
    main = contents.topics[bag.topic]
    where = f"{path} topic {bag.topic}"
    match = match_joints(main.names, robot, options, where)
    if main.position.shape[1] == 0:
        raise DatasetError(f"{where}: the messages carry no positions; choose the topic with joint positions (--topic)")
    notes: list[str] = []
    drive = "current" if bag.effort_unit in CURRENT_SCALE else "tau"
    scale = CURRENT_SCALE.get(bag.effort_unit, 1.0)
    cols = _columns(main, match.log_names, where)
    t_main, clock = _times(main, bag.stamp, notes, where)
    channels = {"q": main.position[:, cols]}
    described = {"q": [f"position[{k}] ({main.names[k]})" for k in cols]}
    if main.velocity.shape[1]:
        channels["dq"] = main.velocity[:, cols]
        described["dq"] = [f"velocity[{k}] ({main.names[k]})" for k in cols]
    source, cols_i, where_i, t_i = main, cols, where, t_main
    if separate:
        source = contents.topics[bag.current_from]
        where_i = f"{path} topic {bag.current_from}"
        cols_i = _columns(source, match.log_names, where_i)
        t_i, clock_i = _times(source, bag.stamp, notes, where_i)
        clock = clock if clock == clock_i else f"{clock} ({bag.topic}), {clock_i} ({bag.current_from})"
        if main.effort.shape[1]:
            notes.append(f"ignored the effort of {bag.topic}; the drive signal is the effort of {bag.current_from}")
    if source.effort.shape[1] == 0:
        raise DatasetError(f"{where_i}: the messages carry no effort; give --current-from a topic whose effort "
                           "holds the currents (or torques)")
    effort = source.effort[:, cols_i]
    drive_values = effort * scale if scale != 1.0 else effort
    drive_cols = [f"effort[{k}] ({source.names[k]})" for k in cols_i]
    fix = "use --stamp log (the bag's receive times) or fix the publisher's header stamps"
    rows = np.arange(1, main.n_messages + 1)
    if separate:
        streams = [Stream(where, "message", t_main, rows, robot.joints, channels, described, fix),
                   Stream(where_i, "message", t_i, np.arange(1, source.n_messages + 1), robot.joints,
                          {drive: drive_values}, {drive: drive_cols}, fix)]
    else:
        streams = [Stream(where, "message", t_main, rows, robot.joints, {**channels, drive: drive_values},
                          {**described, drive: drive_cols}, fix)]
    resampled = resample_streams(streams, options.clean)
    record = {
        "format": "ros2_bag",
        "files": [f.name for f in contents.files],
        "topic": bag.topic,
        "current_from": bag.current_from if separate else "effort",
        "effort_unit": bag.effort_unit,
        "time": clock,
        "velocity": "logged" if "dq" in channels else "derived from positions",
        "messages": {t: m.n_messages for t, m in contents.topics.items()},
        "topics_in_bag": contents.topic_types,
        "columns": {m: {"log_name": j} for j, m in zip(match.log_names, robot.joints)},
    }
    return build_dataset(robot, resampled, "current" if drive == "current" else "torque",
                         source_digest(path, contents.files), record, "sysid.acquisition.import_bag", match, notes)
