"""MCAP round trip, third-party readers, streaming writer, truncation and bad files."""

from __future__ import annotations

import struct
import tempfile
import warnings
import zlib
from io import BytesIO
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import Chunk, Footer, MessageIndex
from mcap.stream_reader import StreamReader, get_chunk_data_stream
from mcap_ros2.decoder import DecoderFactory
from mcap_ros2.writer import Writer as Ros2Writer
from rosbags.highlevel import AnyReader

import sysid.dataset.mcap_io as mcap_io
from sysid.dataset import (
    OPTIONAL_CHANNELS,
    TOPICS,
    Dataset,
    DatasetWarning,
    DatasetWriter,
    read_dataset,
    write_dataset,
)
from sysid.dataset.ros2_schemas import JOINT_STATE, JOINT_STATE_MSGDEF
from sysid.errors import DatasetError, InputError

NAMES = ("joint_1", "joint_2", "joint_3")


def make_dataset(n_samples: int = 50, optional: tuple[str, ...] = OPTIONAL_CHANNELS, seed: int = 0) -> Dataset:
    rng = np.random.default_rng(seed)
    shape = (n_samples, len(NAMES))
    extra = {c: rng.normal(size=shape) for c in optional}
    return Dataset(
        t=0.5 + np.arange(n_samples) * 0.01,
        q=rng.normal(size=shape),
        dq=rng.normal(size=shape),
        current=rng.normal(size=shape),
        tau=rng.normal(size=shape),
        names=NAMES,
        metadata={"robot": "ever6", "seed": seed, "source": {"kind": "sim"}},
        **extra,
    )


def assert_same(a: Dataset, b: Dataset) -> None:
    assert a.names == b.names and a.metadata == b.metadata and a.channels == b.channels
    assert a.t.tobytes() == b.t.tobytes()  # bit for bit: canonical ns times
    for c in a.channels:
        assert getattr(a, c).tobytes() == getattr(b, c).tobytes(), c


def read_quietly(path: Path) -> Dataset:
    with warnings.catch_warnings():
        warnings.simplefilter("error", DatasetWarning)  # a complete file reads without warning
        return read_dataset(path)


finite = st.floats(allow_nan=False, allow_infinity=False)


@settings(max_examples=25, derandomize=True, deadline=None)
@given(data=st.data(), optional=st.sets(st.sampled_from(OPTIONAL_CHANNELS)))
def test_round_trip_is_exact(data: st.DataObject, optional: set[str]) -> None:
    n_samples = data.draw(st.integers(1, 12))
    n = data.draw(st.integers(1, 4))
    names = tuple(data.draw(st.lists(st.text(min_size=1, max_size=8), min_size=n, max_size=n, unique=True)))
    steps = data.draw(st.lists(st.floats(1e-6, 10.0), min_size=n_samples, max_size=n_samples))
    t0 = data.draw(st.floats(0.0, 1e5))
    arrays = {
        c: np.array(data.draw(st.lists(finite, min_size=n_samples * n, max_size=n_samples * n))).reshape(n_samples, n)
        for c in ("q", "dq", "current", "tau", *sorted(optional))
    }
    metadata = data.draw(
        st.dictionaries(st.text(max_size=5), st.one_of(st.none(), st.booleans(), st.integers(), finite, st.text(max_size=5)))
    )
    ds = Dataset(t=t0 + np.cumsum(steps), names=names, metadata=metadata, **arrays)
    with tempfile.TemporaryDirectory() as tmp:
        path = write_dataset(ds, Path(tmp) / "run.mcap")
        assert_same(ds, read_quietly(path))
        assert sorted(p.name for p in Path(tmp).iterdir()) == ["run.mcap"]


def test_plain_mcap_reader_decodes_every_topic(tmp_path: Path) -> None:
    ds = make_dataset(20)
    path = write_dataset(ds, tmp_path / "run.mcap")
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        (meta,) = [m for m in reader.iter_metadata() if m.name == "sysid"]
        assert meta.metadata["schema"] == "sysid.dataset/1"
        rows: dict[str, list[object]] = {}
        for schema, channel, message, msg in reader.iter_decoded_messages():
            assert schema.name == JOINT_STATE and channel.message_encoding == "cdr"
            stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
            assert stamp == message.log_time and tuple(msg.name) == NAMES
            rows.setdefault(channel.topic, []).append(msg)
    assert set(rows) == set(TOPICS)
    for topic, fields in TOPICS.items():
        for field, channel in zip(("position", "velocity", "effort"), fields):
            got = np.array([getattr(m, field) for m in rows[topic]])
            if channel is None:
                assert got.size == 0
            else:
                np.testing.assert_array_equal(got, getattr(ds, channel))


def test_rosbags_reads_the_file(tmp_path: Path) -> None:
    ds = make_dataset(15, optional=("q_ref", "dq_ref"))
    path = write_dataset(ds, tmp_path / "run.mcap")
    # rosbags 0.11 opens a bare .mcap (no rosbag2 metadata.yaml needed).
    with AnyReader([path]) as reader:
        assert {c.topic: c.msgtype for c in reader.connections} == {
            "/joint_states": JOINT_STATE,
            "/motor_current": JOINT_STATE,
            "/reference": JOINT_STATE,
        }
        current = []
        for connection, timestamp, raw in reader.messages():
            msg = reader.deserialize(raw, connection.msgtype)
            assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == timestamp
            if connection.topic == "/motor_current":
                current.append(msg.effort)
                assert len(msg.position) == 0
    np.testing.assert_array_equal(np.array(current), ds.current)


def test_write_dataset_is_atomic(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    target = tmp_path / "run.mcap"
    target.write_bytes(b"old")

    def boom(self: object) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(mcap_io._McapSink, "finish", boom)
    with pytest.raises(OSError, match="disk full"):
        write_dataset(make_dataset(5), target)
    assert target.read_bytes() == b"old" and sorted(tmp_path.iterdir()) == [target]
    with pytest.raises(DatasetError, match="does not exist"):
        write_dataset(make_dataset(5), tmp_path / "missing" / "run.mcap")


def test_streaming_writer_single_samples_and_blocks(tmp_path: Path) -> None:
    ds = make_dataset(40, optional=("q_ref", "tau_ext_true"))
    path = tmp_path / "rec.mcap"
    with DatasetWriter(path, NAMES, ds.metadata, flush_period=0.05) as writer:
        for i in range(10):
            writer.append(ds.t[i], ds.q[i], ds.dq[i], ds.current[i], ds.tau[i], q_ref=ds.q_ref[i], tau_ext_true=ds.tau_ext_true[i])  # type: ignore[index]
        sl = slice(10, 40)
        writer.append(ds.t[sl], ds.q[sl], ds.dq[sl], ds.current[sl], ds.tau[sl], q_ref=ds.q_ref[sl], tau_ext_true=ds.tau_ext_true[sl])  # type: ignore[index]
        assert writer.partial_path.exists() and not path.exists()
        with pytest.raises(DatasetError, match="optional channels"):
            writer.append(1.0, ds.q[0], ds.dq[0], ds.current[0], ds.tau[0])
        with pytest.raises(DatasetError, match="after the previous sample"):
            writer.append(ds.t[0], ds.q[0], ds.dq[0], ds.current[0], ds.tau[0], q_ref=ds.q[0], tau_ext_true=ds.q[0])
        with pytest.raises(DatasetError, match=r"append: q: expected shape \(1, 3\)"):
            writer.append(9.0, ds.q[0, :2], ds.dq[0], ds.current[0], ds.tau[0], q_ref=ds.q[0], tau_ext_true=ds.q[0])
    assert path.exists() and not writer.partial_path.exists()
    assert_same(ds, read_quietly(path))
    with open(path, "rb") as f:  # 0.05 s flush period over 0.4 s of samples: several chunks
        assert make_reader(f).get_summary().statistics.chunk_count >= 7  # type: ignore[union-attr]


def test_streaming_writer_keeps_partial_on_exception_and_flushes_while_open(tmp_path: Path) -> None:
    ds = make_dataset(100, optional=())
    path = tmp_path / "rec.mcap"
    with pytest.raises(RuntimeError, match="recorder failed"), \
            pytest.warns(DatasetWarning, match=r"rec.mcap.partial: the 100 samples .* sysid recover"):
        with DatasetWriter(path, NAMES, ds.metadata, flush_period=0.1) as writer:  # the error names no .partial:
            for i in range(100):  # a warning says where the samples are
                writer.append(ds.t[i], ds.q[i], ds.dq[i], ds.current[i], ds.tau[i])
                if i == 60:
                    # While recording, the bytes on disk already hold all but the last
                    # flush period (0.1 s = 10 samples) of what was appended.
                    with pytest.warns(DatasetWarning, match="recovered"):
                        live = read_dataset(writer.partial_path)
                    assert 61 - 11 <= live.n_samples <= 61
            raise RuntimeError("recorder failed")
    assert not path.exists()
    assert_same(ds, read_quietly(writer.partial_path))


def test_a_recording_that_fails_before_its_first_sample_leaves_no_partial(tmp_path: Path) -> None:
    """A full file system (ENOSPC) before anything was recorded: nothing worth keeping, nothing left."""
    path = tmp_path / "r.mcap"
    with pytest.raises(OSError, match="No space left"):
        with DatasetWriter(path, NAMES, make_dataset(10, optional=()).metadata) as writer:
            assert writer.partial_path.exists()
            raise OSError(28, "No space left on device")
    assert list(tmp_path.iterdir()) == []


def write_file(path: Path, messages: list[tuple[str, dict[str, object], int]], schema: str = JOINT_STATE) -> Path:
    with open(path, "wb") as f:
        writer = Ros2Writer(f)
        msgdef = JOINT_STATE_MSGDEF if schema == JOINT_STATE else "string data\n"
        registered = writer.register_msgdef(schema, msgdef)
        for topic, msg, stamp in messages:
            writer.write_message(topic, registered, msg, log_time=stamp)
        writer.finish()
    return path


def joint_state(stamp: int, names: list[str], effort_only: bool = False) -> dict[str, object]:
    values = [0.5] * len(names)
    return {
        "header": {"stamp": {"sec": 0, "nanosec": stamp}, "frame_id": ""},
        "name": names,
        "position": [] if effort_only else values,
        "velocity": [] if effort_only else values,
        "effort": values,
    }


def test_foreign_but_valid_file_reads_with_reordered_columns(tmp_path: Path) -> None:
    msgs = []
    for k in range(3):
        msgs.append(("/joint_states", joint_state(k, ["a", "b"]), k))
        current = joint_state(k, ["b", "a"], effort_only=True)
        current["effort"] = [2.0, 1.0]
        msgs.append(("/motor_current", current, k))
    with pytest.warns(DatasetWarning, match="no 'sysid' metadata record"):
        ds = read_dataset(write_file(tmp_path / "foreign.mcap", msgs))
    assert ds.names == ("a", "b") and ds.metadata == {}
    np.testing.assert_array_equal(ds.current, [[1.0, 2.0]] * 3)


def bad_files(tmp: Path) -> dict[str, tuple[Path, str]]:
    good = write_dataset(make_dataset(30), tmp / "good.mcap").read_bytes()
    (tmp / "empty.mcap").write_bytes(b"")
    (tmp / "text.mcap").write_text("t,q\n0,1\n")
    (tmp / "magic.mcap").write_bytes(good[:5])
    corrupt = bytearray(good)
    at = good.index(b"zstd") + 40  # inside the compressed data of the first chunk
    corrupt[at : at + 16] = bytes(16)
    (tmp / "corrupt.mcap").write_bytes(bytes(corrupt))
    other = [("/odom", joint_state(1, ["a"]), 1)]
    mixed = [("/joint_states", joint_state(k, ["a", "b"] if k < 2 else ["a", "c"]), k) for k in range(3)]
    mixed += [("/motor_current", joint_state(k, ["a", "b"], True), k) for k in range(3)]
    cross = [("/joint_states", joint_state(1, ["a", "b"]), 1), ("/motor_current", joint_state(1, ["a", "z"], True), 1)]
    no_current = [("/joint_states", joint_state(1, ["a"]), 1)]
    write_file(tmp / "string.mcap", [("/joint_states", {"data": "x"}, 1)], schema="std_msgs/msg/String")
    return {
        "missing": (tmp / "nope.mcap", "no such file"),
        "empty": (tmp / "empty.mcap", "empty"),
        "text": (tmp / "text.mcap", "not an MCAP file"),
        "magic": (tmp / "magic.mcap", "truncated to 5 bytes"),
        "corrupt": (tmp / "corrupt.mcap", "damaged MCAP record"),
        "no_joint_states": (write_file(tmp / "other.mcap", other), "no /joint_states samples"),
        "mixed_names": (write_file(tmp / "mixed.mcap", mixed), "message 2 names joints ['a', 'c']"),
        "cross_names": (write_file(tmp / "cross.mcap", cross), "/motor_current names joints ['a', 'z']"),
        "no_current": (write_file(tmp / "nocur.mcap", no_current), "no /motor_current samples"),
        "schema": (tmp / "string.mcap", "expected sensor_msgs/msg/JointState"),
        "directory": (tmp, "cannot read the file"),
    }


def test_bad_files_raise_one_line_dataset_error(tmp_path: Path) -> None:
    for label, (path, needle) in bad_files(tmp_path).items():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DatasetWarning)
            with pytest.raises(DatasetError) as exc_info:
                read_dataset(path)
        text = str(exc_info.value)
        assert "\n" not in text and str(path) in text and needle in text, (label, text)


def test_truncation_at_any_offset_recovers_a_prefix_or_raises_dataset_error(tmp_path: Path) -> None:
    ds = make_dataset(120, optional=("q_ref", "tau_motor_true"))
    path = tmp_path / "full.mcap"
    with DatasetWriter(path, NAMES, ds.metadata, flush_period=0.05) as writer:
        for i in range(ds.n_samples):
            writer.append(ds.t[i], ds.q[i], ds.dq[i], ds.current[i], ds.tau[i], q_ref=ds.q_ref[i], tau_motor_true=ds.tau_motor_true[i])  # type: ignore[index]
    data = path.read_bytes()
    rng = np.random.default_rng(2024)
    offsets = sorted({*rng.integers(0, len(data), 150).tolist(), 0, 8, len(data) - 1})
    recovered = []
    cut = tmp_path / "cut.mcap"
    for offset in offsets:
        cut.write_bytes(data[:offset])
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                got = read_dataset(cut)
            except DatasetError as exc:
                assert "\n" not in str(exc)
                continue
        assert [w.category for w in caught] == [DatasetWarning]
        assert str(cut) in str(caught[0].message) and f"recovered {got.n_samples} whole samples" in str(caught[0].message)
        k = got.n_samples
        assert_same(ds.slice_time(stop=float(ds.t[k - 1]) + 1e-6), got)
        recovered.append(k)
    # Chunks of 0.05 s (5 samples): most cuts recover something, and the counts vary.
    assert len(recovered) > 100 and len(set(recovered)) > 10


def test_file_structure_indexes_and_crcs_follow_the_mcap_spec(tmp_path: Path) -> None:
    ds = make_dataset(64, optional=("tau_ext_true",))
    path = tmp_path / "rec.mcap"
    with DatasetWriter(path, NAMES, ds.metadata, flush_period=0.1) as writer:
        for lo in range(0, 64, 8):  # blocks of 8 samples, chunks of about 10
            sl = slice(lo, lo + 8)
            writer.append(ds.t[sl], ds.q[sl], ds.dq[sl], ds.current[sl], ds.tau[sl], tau_ext_true=ds.tau_ext_true[sl])  # type: ignore[index]
    data = path.read_bytes()
    # Every record parses and every chunk CRC holds.
    records = list(StreamReader(BytesIO(data), validate_crcs=True).records)
    footer = records[-1]
    assert isinstance(footer, Footer)
    footer_at = len(data) - 8 - (1 + 8 + 8 + 8 + 4)
    assert footer.summary_crc == zlib.crc32(data[footer.summary_start : footer_at + 1 + 8 + 8 + 8])
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        assert summary.statistics.message_count == 3 * 64
        assert set(summary.statistics.channel_message_counts.values()) == {64}
        topics = {c.id: c.topic for c in summary.channels.values()}
        window = [m.log_time for _, _, m in reader.iter_messages(topics=["/motor_current"], starting_at=int(0.6e9), ending_before=int(0.9e9))]
        assert window == [int(round(x * 1e9)) for x in ds.t if 0.6 <= x < 0.9]
    for index in summary.chunk_indexes:
        opcode, length = struct.unpack_from("<BQ", data, index.chunk_start_offset)
        assert opcode == Opcode.CHUNK and length + 9 == index.chunk_length
        chunk = Chunk.read(ReadDataStream(BytesIO(data[index.chunk_start_offset + 9 : index.chunk_start_offset + index.chunk_length])))
        stream, size = get_chunk_data_stream(chunk, validate_crc=True)
        raw = stream.read(size)
        for channel_id, offset in index.message_index_offsets.items():
            opcode, length = struct.unpack_from("<BQ", data, offset)
            assert opcode == Opcode.MESSAGE_INDEX
            entries = MessageIndex.read(ReadDataStream(BytesIO(data[offset + 9 : offset + 9 + length]))).records
            for log_time, at in entries:
                assert raw[at] == Opcode.MESSAGE
                cid, _, stamp = struct.unpack_from("<HIQ", raw, at + 9)
                assert (cid, stamp) == (channel_id, log_time) and topics[cid] in TOPICS
                assert index.message_start_time <= log_time <= index.message_end_time


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
def test_every_compression_round_trips_and_opens_in_rosbags(tmp_path: Path, compression: str) -> None:
    ds = make_dataset(30)
    path = write_dataset(ds, tmp_path / "run.mcap", compression=compression)  # type: ignore[arg-type]
    assert_same(ds, read_quietly(path))
    with AnyReader([path]) as reader:
        assert sum(1 for _ in reader.messages()) == 30 * len(TOPICS)


def test_writer_argument_errors(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="compression"):
        write_dataset(make_dataset(3), tmp_path / "a.mcap", compression="gzip")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="flush_period"):
        DatasetWriter(tmp_path / "b.mcap", NAMES, flush_period=0.0)
    with pytest.raises(DatasetError, match="duplicates"):
        DatasetWriter(tmp_path / "c.mcap", ("a", "a"))
    assert list(tmp_path.iterdir()) == []
    writer = DatasetWriter(tmp_path / "d.mcap", NAMES)
    with pytest.raises(DatasetError, match=r"append: tau: expected finite values, got nan at row 0, column 1"):
        writer.append(0.0, np.zeros(3), np.zeros(3), np.zeros(3), np.array([0.0, np.nan, 0.0]))
    with pytest.raises(DatasetError, match="no sample was appended"):
        writer.close()
    with pytest.raises(InputError, match="append after close"):
        writer.append(0.0, np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3))
