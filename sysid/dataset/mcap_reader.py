"""Reading dataset MCAP files back into a :class:`~sysid.dataset.record.Dataset`.

The file is read front to back, record by record, without relying on the summary section, so
a truncated file (killed recording, cut download) yields every whole record before the cut.
Whole samples are those whose stamp appears on ``/joint_states`` and on every other dataset
topic present; anything else is dropped consistently and reported with a
:class:`DatasetWarning`, as is a missing footer. Malformed files raise a one-line
:class:`~sysid.errors.DatasetError` naming the file and the fix.
"""

from __future__ import annotations

import json
import os
import struct
import warnings
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path
from typing import Any

import numpy as np
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Metadata, Schema
from mcap.stream_reader import get_chunk_data_stream

from sysid.dataset.mcap_io import METADATA_NAME, SCHEMA_VERSION, TOPICS
from sysid.dataset.record import Dataset
from sysid.dataset.ros2_schemas import JOINT_STATE, decode_joint_states
from sysid.errors import DatasetError, DatasetWarning
from sysid.paths import check_input

__all__ = ["read_dataset"]

_MAGIC = b"\x89MCAP0\r\n"
_MESSAGE_HEAD = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time
_CHANNEL_ID = struct.Struct("<H")
#: Most records in one period of a chunk's message pattern (one per topic of a sample).
_MAX_PERIOD = 16


@dataclass
class _Scan:
    """What a front-to-back pass over an MCAP file found."""

    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    messages: dict[int, list[memoryview | np.ndarray]] = field(default_factory=dict)  # payloads, or (M, bytes) rows
    metadata: dict[str, str] | None = None
    complete: bool = False
    end: int = 0  # offset just after the last whole record

    def add_records(self, data: memoryview, pos: int, top: bool) -> int:
        """Parse the records in ``data[pos:]``; return the end of the last whole one."""
        size = len(data)
        if not top and pos == 0 and self._add_message_rows(data):
            return size
        while pos + 9 <= size:
            opcode, length = struct.unpack_from("<BQ", data, pos)
            start, stop = pos + 9, pos + 9 + length
            if stop > size:
                break
            body = data[start:stop]
            if opcode == Opcode.MESSAGE:
                cid = _MESSAGE_HEAD.unpack_from(body, 0)[0]
                self.messages.setdefault(cid, []).append(body[_MESSAGE_HEAD.size :])
            elif opcode == Opcode.CHUNK and top:
                chunk = Chunk.read(ReadDataStream(BytesIO(body)))
                stream, n = get_chunk_data_stream(chunk, validate_crc=True)
                self.add_records(memoryview(stream.read(n)), 0, top=False)
            elif opcode == Opcode.SCHEMA:
                schema = Schema.read(ReadDataStream(BytesIO(body)))
                self.schemas[schema.id] = schema
            elif opcode == Opcode.CHANNEL:
                channel = Channel.read(ReadDataStream(BytesIO(body)))
                self.channels[channel.id] = channel
            elif opcode == Opcode.METADATA and top:
                record = Metadata.read(ReadDataStream(BytesIO(body)))
                if record.name == METADATA_NAME:
                    self.metadata = record.metadata
            elif opcode == Opcode.FOOTER and top:
                self.complete = bytes(data[stop : stop + 8]) == _MAGIC
                return stop
            pos = stop
        return pos

    def _add_message_rows(self, data: memoryview) -> bool:
        """A chunk of message records only, their channels and lengths repeating with a period
        (what sysid writes: one message per topic per sample): each channel's messages added as one
        (messages, bytes) uint8 array, without a record-by-record walk. False, with nothing added,
        for any other chunk (the record-by-record parse then reads it)."""
        size = len(data)
        pattern: list[tuple[int, int, int]] = []  # (offset in the period, channel id, record length)
        pos = 0
        while pos + 9 + _MESSAGE_HEAD.size <= size and len(pattern) <= _MAX_PERIOD:
            opcode, length = struct.unpack_from("<BQ", data, pos)
            if opcode != Opcode.MESSAGE or length < _MESSAGE_HEAD.size:
                return False
            cid = _CHANNEL_ID.unpack_from(data, pos + 9)[0]
            if pattern and cid == pattern[0][1]:
                break
            pattern.append((pos, cid, length))
            pos += 9 + length
        period = pos
        if not pattern or period > size or size % period or len({c for _, c, _ in pattern}) != len(pattern):
            return False
        rows = np.frombuffer(data, dtype=np.uint8).reshape(-1, period)  # (periods, bytes of one)
        for off, cid, length in pattern:  # every period holds the same records: opcode, length, channel
            head = np.frombuffer(struct.pack("<BQ", Opcode.MESSAGE, length) + _CHANNEL_ID.pack(cid), dtype=np.uint8)
            if not np.array_equal(rows[:, off:off + head.size], np.broadcast_to(head, (len(rows), head.size))):
                return False
        for off, cid, length in pattern:
            self.messages.setdefault(cid, []).append(rows[:, off + 9 + _MESSAGE_HEAD.size:off + 9 + length])
        return True


def _scan(path: Path, data: bytes) -> _Scan:
    """Check the magic and parse every whole record of the file."""
    if not data:
        raise DatasetError(f"{path}: the file is empty (0 bytes); re-record or re-import the dataset")
    if not data.startswith(_MAGIC):
        if _MAGIC.startswith(data):
            raise DatasetError(f"{path}: truncated to {len(data)} bytes, no data left; re-record it")
        raise DatasetError(
            f"{path}: not an MCAP file (starts with {data[:8]!r}); give a .mcap dataset "
            "written by sysid record or sysid import"
        )
    scan = _Scan()
    try:
        scan.end = scan.add_records(memoryview(data), len(_MAGIC), top=True)
    except Exception as exc:  # any parse failure of a whole record means damage, not truncation
        raise DatasetError(
            f"{path}: damaged MCAP record ({type(exc).__name__}: {exc}); the file is corrupt, "
            "re-record or re-import it"
        ) from None
    return scan


def _topic_messages(path: Path, scan: _Scan) -> dict[str, list[memoryview]]:
    """Group the messages of the dataset topics, checking their schema."""
    by_topic: dict[str, list[memoryview]] = {}
    for cid, channel in scan.channels.items():
        if channel.topic not in TOPICS:
            continue
        schema = scan.schemas.get(channel.schema_id)
        if schema is None or schema.name != JOINT_STATE or channel.message_encoding != "cdr":
            got = f"{schema.name if schema else 'no schema'} in {channel.message_encoding!r}"
            raise DatasetError(
                f"{path}: topic {channel.topic} holds {got}; expected {JOINT_STATE} in 'cdr' "
                "(convert foreign bags with sysid import)"
            )
        msgs = scan.messages.get(cid, [])
        if msgs:
            by_topic.setdefault(channel.topic, []).extend(msgs)
    return by_topic


def _metadata(path: Path, scan: _Scan) -> tuple[dict[str, Any], list[str] | None]:
    """Decode the ``sysid`` metadata record: (metadata, joint names or None)."""
    if scan.metadata is None:
        warnings.warn(
            f"{path}: no '{METADATA_NAME}' metadata record; the dataset metadata is empty",
            DatasetWarning,
            stacklevel=3,
        )
        return {}, None
    schema = scan.metadata.get("schema")
    if schema != SCHEMA_VERSION:
        raise DatasetError(
            f"{path}: metadata schema {schema!r} is not {SCHEMA_VERSION!r}; read it with the "
            "sysid version that wrote it, or re-import the data"
        )
    try:
        metadata = json.loads(scan.metadata.get("metadata", "{}"))
        joints = json.loads(scan.metadata["joints"]) if "joints" in scan.metadata else None
    except ValueError as exc:
        raise DatasetError(f"{path}: metadata record is not valid JSON ({exc}); re-import the data") from None
    if not isinstance(metadata, dict):
        raise DatasetError(f"{path}: metadata is a JSON {type(metadata).__name__}, expected an object; re-import")
    return metadata, joints


def read_dataset(path: str | os.PathLike[str]) -> Dataset:
    """Read a dataset MCAP file (complete, or truncated by a crash or a cut copy).

    Args:
        path: the ``.mcap`` file (or a ``.partial`` left by a killed recorder).

    Returns:
        The dataset: t (N,) [s]; q (N, n) [rad], dq [rad/s], current [A], tau [N·m]; the
        optional channels whose topics the file holds; names and metadata as written.

    Raises:
        DatasetError: missing, empty, non-MCAP or damaged file; no ``/joint_states`` or
            ``/motor_current`` samples; joint names inconsistent across messages or topics.

    Warns:
        DatasetWarning: the file is truncated, or samples were dropped because some topic
            lacks their stamp (message names the file and how many samples were kept).
    """
    path = Path(path)
    if os.path.lexists(path) and not path.is_dir():  # a pipe or device: refused before it is opened (it may block)
        check_input(path, what="dataset", error=DatasetError)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise DatasetError(f"{path}: no such file; check the path (record or import a dataset first)") from None
    except OSError as exc:
        raise DatasetError(f"{path}: cannot read the file ({exc.strerror}); give a readable .mcap file") from None
    scan = _scan(path, data)
    cut = "" if scan.complete else f" (the file is truncated after byte {scan.end} of {len(data)})"
    by_topic = _topic_messages(path, scan)
    for required in ("/joint_states", "/motor_current"):
        if required not in by_topic:
            found = sorted({c.topic for c in scan.channels.values()})
            raise DatasetError(
                f"{path}: no {required} samples{cut}; topics found: {found}; expected a sysid "
                "dataset (convert other bags with sysid import)"
            )
    metadata, joints = _metadata(path, scan)
    decoded = {}
    for topic, msgs in by_topic.items():
        try:
            decoded[topic] = decode_joint_states(msgs)
        except ValueError as exc:
            raise DatasetError(f"{path}: topic {topic}: {exc}; write one joint list per file") from None
    stamps, names, _ = decoded["/joint_states"]
    if joints is not None and list(names) != joints:
        raise DatasetError(
            f"{path}: /joint_states names {list(names)} but the metadata lists {joints}; the file "
            "is inconsistent, re-record or re-import it"
        )
    keep = np.ones(len(stamps), dtype=bool)
    for topic_stamps, _, _ in decoded.values():
        keep &= np.isin(stamps, topic_stamps)
    t_ns = np.sort(stamps[keep])
    if len(t_ns) == 0:
        raise DatasetError(
            f"{path}: no whole sample (stamp on every topic){cut}; re-record or re-import it"
        )
    channels: dict[str, np.ndarray] = {}
    for topic, (topic_stamps, topic_names, arrays) in decoded.items():
        if sorted(topic_names) != sorted(names):
            raise DatasetError(
                f"{path}: topic {topic} names joints {list(topic_names)}, /joint_states names "
                f"{list(names)}; the file is inconsistent, re-record or re-import it"
            )
        if len(np.unique(topic_stamps)) != len(topic_stamps):
            raise DatasetError(
                f"{path}: topic {topic} has several messages with the same stamp; the file is "
                "inconsistent, re-record or re-import it"
            )
        carried = [c for c in TOPICS[topic] if c]
        got = [c for c, v in zip(TOPICS[topic], arrays) if c and v.shape[1]]
        complete = bool(got) if topic == "/reference" else got == carried
        if not complete or any(v.shape[1] not in (0, len(names)) for v in arrays):
            raise DatasetError(
                f"{path}: topic {topic} carries {got} with {[v.shape[1] for v in arrays]} values, "
                f"expected {carried} with {len(names)} each; re-record or re-import it"
            )
        order = np.argsort(topic_stamps, kind="stable")
        rows = order[np.searchsorted(topic_stamps, t_ns, sorter=order)]
        cols = [topic_names.index(x) for x in names]
        for channel, values in zip(TOPICS[topic], arrays):
            if channel is not None and values.shape[1]:
                channels[channel] = values[rows][:, cols]
    dropped = len(stamps) - len(t_ns)
    try:
        ds = Dataset(t_ns / 1e9, names=names, metadata=metadata, **channels)
    except DatasetError as exc:
        raise DatasetError(f"{path}: {exc}") from None
    if cut or dropped:
        _warn_recovered(path, ds.n_samples, float(ds.t[0]), float(ds.t[-1]), cut, dropped)
    return ds


def _warn_recovered(path: Path, samples: int, t_first: float, t_last: float, cut: str, dropped: int) -> None:
    """The one warning of a truncated or inconsistent file (both readers use it)."""
    warnings.warn(
        f"{path}: recovered {samples} whole samples (t = {t_first:.3f} .. {t_last:.3f} s){cut}"
        + (f"; dropped {dropped} /joint_states samples missing on other topics" if dropped else ""),
        DatasetWarning,
        stacklevel=3,
    )
