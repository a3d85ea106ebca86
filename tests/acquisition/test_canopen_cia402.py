"""CiA 402 units and states, and the frame decoder's rules on frames made by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sysid.acquisition.canopen import cia402 as c
from sysid.acquisition.canopen.cia402 import JointScale
from sysid.acquisition.canopen.decode import CycleDecoder
from sysid.dataset.can_frames import CanFrames, decode_can_frames, encode_can_frames
from sysid.model.drives import MotorSpec
from sysid.model.drives_yaml import parse_drives

DRIVES = parse_drives({"joints": {"a": {"node_id": 1, "sign": -1, "offset_deg": 10},
                                  "b": {"node_id": 2, "counts_per_rev": 4096}}})
MOTORS = (MotorSpec(gear_ratio=100.0, torque_constant=0.05), MotorSpec(gear_ratio=50.0, torque_constant=0.02))


def test_joint_scale_round_trips_through_drive_units():
    scale = JointScale.of(DRIVES.drives, MOTORS)
    q = np.array([0.3, -1.2])
    counts = scale.counts(q)
    assert counts[1] == round(-1.2 * 4096 * 50 / (2 * math.pi))
    # one encoder count is 2π/(16384·100) rad = 3.8e-6 rad: the round trip is exact to half of it
    assert np.abs(scale.q(counts) - q).max() <= 0.5 * 2 * math.pi / (4096 * 50) + 1e-15
    assert scale.q(np.array([0, 0]))[0] == pytest.approx(math.radians(10))  # the offset
    dq = np.array([0.5, -2.0])
    assert np.abs(scale.dq(scale.velocity(dq)) - dq).max() < 1e-6  # 1e-3 rpm on the motor side
    assert scale.current(scale.milliamps(np.array([1.2345, -0.5]))) == pytest.approx([1.234, -0.5], abs=1e-3)
    assert scale.velocity(np.array([1.0, 0.0]))[0] < 0  # sign -1: the drive turns the other way


@pytest.mark.parametrize("word, state", [(0x0240, "switch on disabled"), (0x0221, "ready to switch on"),
                                         (0x0223, "switched on"), (0x1227, "operation enabled"),
                                         (0x0207, "quick stop active"), (0x0208, "fault"), (0x2208, "fault")])
def test_statusword_states(word, state):
    assert c.state_of(word) == state
    assert c.is_quick_stop(word) == (state == "quick stop active")
    assert c.is_enabled(word) == (state == "operation enabled")


def _frames(rows):
    data = np.zeros((len(rows), 8), dtype=np.uint8)
    for k, (_, _, payload) in enumerate(rows):
        data[k, :len(payload)] = np.frombuffer(payload, dtype=np.uint8)
    return CanFrames(np.array([r[0] for r in rows]), np.array([r[1] for r in rows]),
                     np.array([len(r[2]) for r in rows]), data, np.zeros(len(rows), dtype=bool),
                     np.zeros(len(rows), dtype=np.int64))


def _period(t, counter, sw=0x1227, pos=(100, 200), ma=(10, -20), target=(5, 6)):
    rows = [(t, c.SYNC_ID, bytes([counter]))]
    for k, node in enumerate((1, 2)):
        rows.append((t + 1e-4 * (k + 1), c.TPDO1 + node, c.pack_tpdo1(sw, pos[k])))
        rows.append((t + 2e-4 * (k + 1), c.TPDO2 + node, c.pack_tpdo2(1000, ma[k])))
        rows.append((t + 5e-4 + 1e-4 * k, c.RPDO2 + node, c.pack_controlword(0x000F)))
        rows.append((t + 6e-4 + 1e-4 * k, c.RPDO1 + node, c.pack_rpdo(target[k], 0)))
    return rows


def test_decoder_keeps_the_first_unbroken_run_of_powered_periods():
    scale = JointScale.of(DRIVES.drives, MOTORS)
    rows = _period(0.0, 1, sw=0x0221)  # not yet enabled: left out
    rows += _period(0.01, 2) + _period(0.02, 3, target=(7, 8)) + _period(0.03, 4)
    rows += _period(0.06, 7)  # two SYNC never came: the grid breaks, nothing more is kept
    decoder = CycleDecoder(DRIVES, scale)
    out = decoder.feed(_frames(rows))
    assert len(decoder.finish()) == 0  # the last period comes after the gap
    assert list(out.cycle) == [1, 2, 3] and np.allclose(out.t, [0.01, 0.02, 0.03])
    assert np.allclose(out.current[0], scale.current(np.array([10, -20])))
    # the reference at SYNC k is the target activated at SYNC k-1 (sent in period k-2): (7, 8), sent in the
    # period at 0.02 s, is still ahead at 0.03 s
    assert np.allclose(out.q_ref[1], scale.q(np.array([5, 6])))
    assert np.allclose(out.q_ref[2], scale.q(np.array([5, 6])))
    assert decoder.ended


def test_can_frames_survive_their_cdr_encoding():
    frames = _frames(_period(0.25, 9))
    back = decode_can_frames([bytes(r) for r in encode_can_frames(frames)])
    assert np.array_equal(back.can_id, frames.can_id) and np.array_equal(back.data, frames.data)
    assert np.abs(back.t - frames.t).max() < 1e-9  # 1 ns stamps
