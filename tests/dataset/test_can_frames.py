"""The /can/frames topic beside the JointState topics of a recording: written in the same chunks, read back by
sysid, mcap and rosbags."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sysid.dataset import DatasetWriter, read_dataset
from sysid.dataset.can_frames import CAN_FRAME, CAN_FRAME_MSGDEF, CAN_TOPIC, CanFrames, encode_can_frames, \
    read_can_frames
from sysid.errors import DatasetError, InputError


def _frames(t0: float, m: int, cycle: int) -> CanFrames:
    data = np.arange(8 * m, dtype=np.uint8).reshape(m, 8)
    return CanFrames(t0 + 1e-4 * np.arange(m), 0x180 + np.arange(m), np.full(m, 6), data,
                     np.arange(m) % 2 == 0, np.full(m, cycle))


@pytest.fixture()
def recording(tmp_path):
    path = tmp_path / "run.mcap"
    names = ("a", "b")
    with DatasetWriter(path, names, {"source": "test"}, flush_period=0.02) as writer:
        handle = writer.add_topic(CAN_TOPIC, CAN_FRAME, CAN_FRAME_MSGDEF)
        for k in range(10):
            frames = _frames(0.01 * k, 5, k)
            writer.append_messages(handle, frames.t, encode_can_frames(frames))
            writer.append(0.01 * k, np.full(2, k), np.zeros(2), np.ones(2), np.ones(2))
    return path


def test_frames_and_samples_read_back(recording):
    ds = read_dataset(recording)
    assert ds.n_samples == 10 and np.array_equal(ds.q[:, 0], np.arange(10.0))
    frames = read_can_frames(recording)
    assert len(frames) == 50 and np.array_equal(frames.cycle, np.repeat(np.arange(10), 5))
    assert np.array_equal(frames.data[:5], _frames(0.0, 5, 0).data) and frames.tx[:2].tolist() == [True, False]
    assert np.abs(frames.t[5:10] - _frames(0.01, 5, 1).t).max() < 1e-9  # 1 ns stamps


def test_rosbags_decodes_the_frames_from_their_schema(recording):
    from rosbags.highlevel import AnyReader

    with AnyReader([Path(recording)]) as reader:
        conn = next(c for c in reader.connections if c.topic == CAN_TOPIC)
        msgs = [reader.deserialize(raw, conn.msgtype) for _, _, raw in reader.messages(connections=[conn])]
    assert conn.msgtype == CAN_FRAME and len(msgs) == 50
    assert msgs[7].id == 0x182 and msgs[7].dlc == 6 and msgs[7].cycle == 1 and list(msgs[7].data) == list(range(16, 24))


def test_a_dataset_topic_name_is_refused_and_files_without_frames_say_so(tmp_path):
    with DatasetWriter(tmp_path / "x.mcap", ("a",)) as writer:
        with pytest.raises(InputError, match="carries dataset channels"):
            writer.add_topic("/joint_states", CAN_FRAME, CAN_FRAME_MSGDEF)
        writer.append(0.0, np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(1))
    with pytest.raises(DatasetError, match="no /can/frames topic"):
        read_can_frames(tmp_path / "x.mcap")
