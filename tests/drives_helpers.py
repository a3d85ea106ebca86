"""Shared pieces of the CANopen tests: a drives spec for a robot, a short trajectory, frame queries."""

from __future__ import annotations

import numpy as np

from sysid.acquisition.canopen import cia402 as c
from sysid.dataset.can_frames import CanFrames
from sysid.model.drives_yaml import DrivesSpec, parse_drives


def drives_for(robot, **top) -> DrivesSpec:
    """A drives spec with node ids 1..n in the robot's joint order (1 Mbit/s, 10 ms SYNC unless given)."""
    joints = top.pop("joints", {})
    return parse_drives({"bus": {"interface": "socketcan", "channel": "can0", "bitrate": 1_000_000}, **top,
                         "joints": {j: {"node_id": k + 1, **joints.get(j, {})} for k, j in enumerate(robot.joints)}},
                        "test drives")


def controlwords(frames: CanFrames, node_ids) -> list[tuple[float, int, int]]:
    """(t, node id, controlword) of every controlword (RPDO2) the master sent."""
    out = []
    for k in np.flatnonzero(frames.tx):
        node = int(frames.can_id[k]) - c.RPDO2
        if node in node_ids:
            out.append((float(frames.t[k]), node, c.unpack_controlword(frames.payload(k))))
    return out


def statuswords(frames: CanFrames, node_ids) -> list[tuple[float, int, int]]:
    """(t, node id, statusword) of every TPDO1 the master received."""
    out = []
    for k in np.flatnonzero(~frames.tx):
        node = int(frames.can_id[k]) - c.TPDO1
        if node in node_ids:
            out.append((float(frames.t[k]), node, c.unpack_tpdo1(frames.payload(k))[0]))
    return out
