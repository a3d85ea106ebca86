"""Reading ``sensor_msgs/msg/JointState`` topics from a foreign ROS 2 bag stored as MCAP.

A ROS 2 bag is a directory with ``metadata.yaml`` and one or more ``.mcap`` files (the
``mcap`` storage plugin of rosbag2, or ``rosbags``), or a bare ``.mcap`` file. This module
reads the requested JointState topics front to back with ``mcap``'s CRC-checking stream reader
and decodes them with the vectorised CDR codec of :mod:`sysid.dataset.ros2_schemas`. It does
no cleaning and knows nothing of robots: :mod:`sysid.acquisition.import_bag` does that.

Every failure is a one-line :class:`~sysid.errors.DatasetError` naming the file or topic and
the fix: a missing, empty, truncated, damaged or non-MCAP file (including sqlite3 bags), a
file-compressed bag, a topic that is absent, of another type or without messages, and
messages that name different joints.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from mcap.exceptions import EndOfFile
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader

from sysid.dataset.ros2_schemas import JOINT_STATE, decode_joint_state, decode_joint_states
from sysid.errors import DatasetError
from sysid.paths import check_input, inside, read_input_bytes, shown

__all__ = ["BagTopic", "BagContents", "bag_files", "read_joint_state_topics"]

_BATCH = 20_000  # messages decoded per call of the vectorised decoder
_MAGIC = b"\x89MCAP0\r\n"


@dataclass(frozen=True)
class BagTopic:
    """The messages of one JointState topic, in log-time order (as ``ros2 bag play`` sends them).

    Attributes:
        topic: topic name.
        log_ns: (M,) int64 log (receive) times [ns], non-decreasing.
        stamp_ns: (M,) int64 header stamps [ns], in the same order (not checked).
        names: the n joint names every message carries, in message order.
        position: (M, n) float64 as logged (ROS: [rad]) or (M, 0) when the field is empty.
        velocity: (M, n) float64 (ROS: [rad/s]) or (M, 0).
        effort: (M, n) float64 (ROS: [N·m], or a current) or (M, 0).
    """

    topic: str
    log_ns: np.ndarray
    stamp_ns: np.ndarray
    names: tuple[str, ...]
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray

    def __post_init__(self) -> None:
        m = len(self.log_ns)
        if self.stamp_ns.shape != (m,) or any(
            a.ndim != 2 or a.shape[0] != m or a.shape[1] not in (0, len(self.names))
            for a in (self.position, self.velocity, self.effort)
        ):
            raise DatasetError(f"topic {self.topic}: inconsistent decoded arrays (internal error)")

    @property
    def n_messages(self) -> int:
        """Number of messages M."""
        return len(self.log_ns)


@dataclass(frozen=True)
class BagContents:
    """What :func:`read_joint_state_topics` read.

    Attributes:
        path: the bag (directory or ``.mcap`` file) as given.
        files: the ``.mcap`` files read, in order.
        topic_types: every topic of the bag -> its message type.
        topics: each requested topic -> its messages.
    """

    path: Path
    files: tuple[Path, ...]
    topic_types: dict[str, str]
    topics: dict[str, BagTopic]


def bag_files(path: str | os.PathLike[str]) -> tuple[Path, ...]:
    """The ``.mcap`` files of a bag: the file itself, or those listed in ``metadata.yaml``.

    Raises:
        DatasetError: no such path, a non-MCAP or compressed bag, or a directory without files.
    """
    path = Path(path)
    if os.path.lexists(path):
        check_input(path, what="bag", folder_ok=True, error=DatasetError)  # never a pipe, device or symlink loop
    if path.is_file():
        return (path,)
    if not path.is_dir():
        raise DatasetError(f"{path}: no such file or directory; give a ROS 2 bag directory or a .mcap file")
    meta = path / "metadata.yaml"
    if meta.is_file():
        try:
            text = read_input_bytes(meta, what="bag metadata").decode("utf-8")
            info = (yaml.safe_load(text) or {}).get("rosbag2_bagfile_information", {})
        except (yaml.YAMLError, UnicodeDecodeError, AttributeError) as exc:
            raise DatasetError(f"{meta}: unreadable bag metadata ({type(exc).__name__}); repair or delete it") from None
        storage = info.get("storage_identifier", "mcap")
        if storage != "mcap":
            raise DatasetError(
                f"{path}: the bag uses storage {storage!r}; expected 'mcap'; convert it with "
                "`ros2 bag convert` (storage_id: mcap) or `rosbags-convert`"
            )
        if info.get("compression_mode"):
            raise DatasetError(
                f"{path}: the bag is compressed per {info['compression_mode']} "
                f"({info.get('compression_format')}); decompress it first with `ros2 bag convert`"
            )
        listed = [path / p for p in _contained(path, meta, info.get("relative_file_paths") or [])]
        missing = [p.name for p in listed if not p.is_file()]
        if missing:
            raise DatasetError(f"{path}: metadata.yaml lists {missing}, which are missing; copy the whole bag")
        if listed:
            return tuple(listed)
    found = tuple(sorted(path.glob("*.mcap")))
    if not found:
        raise DatasetError(f"{path}: no .mcap file in the directory; give a ROS 2 bag recorded with storage mcap")
    return found


def _contained(bag: Path, meta: Path, listed: object) -> list[str]:
    """The bag's ``relative_file_paths``, each a relative path inside the bag's folder.

    Raises:
        DatasetError: not a list of strings, or a path that leaves the folder (absolute, ``..``,
            or a symbolic link pointing out): a bag names only its own files.
    """
    if not isinstance(listed, list) or not all(isinstance(p, str) for p in listed):
        raise DatasetError(f"{meta}: relative_file_paths must be a list of file names; repair or delete metadata.yaml")
    for name in listed:
        if Path(name).is_absolute() or not inside(bag, name):
            raise DatasetError(f"{meta}: relative_file_paths lists {shown(name)}, which is outside the bag folder; "
                               "a bag names only its own files: repair metadata.yaml or delete it")
    return listed


def _check_head(file: Path) -> None:
    """Reject empty, sqlite3 and other non-MCAP files with a clear line."""
    check_input(file, what="bag file", error=DatasetError)
    try:
        with open(file, "rb") as stream:
            head = stream.read(16)
    except OSError as exc:
        raise DatasetError(f"{file}: cannot read the file ({exc.strerror}); check its permissions") from None
    if not head:
        raise DatasetError(f"{file}: the file is empty (0 bytes); copy the bag again or re-record it")
    if head.startswith(b"SQLite format 3"):
        raise DatasetError(
            f"{file}: a sqlite3 (.db3) bag; expected MCAP; convert it with `ros2 bag convert` (storage_id: mcap)"
        )
    if len(head) < len(_MAGIC) and _MAGIC.startswith(head):
        raise DatasetError(f"{file}: truncated to {len(head)} bytes, no data; copy the bag again")
    if not head.startswith(_MAGIC):
        raise DatasetError(f"{file}: not an MCAP file (it does not start with the MCAP magic bytes); give a ROS 2 bag in MCAP format")


class _Collector:
    """Raw messages of one topic, decoded in batches."""

    def __init__(self, topic: str) -> None:
        self.topic = topic
        self.raw: list[bytes] = []
        self.log: list[int] = []
        self.parts: list[tuple[np.ndarray, list[np.ndarray]]] = []
        self.names: tuple[str, ...] | None = None
        self.counts: tuple[int, ...] | None = None
        self.decoded = 0

    def add(self, data: bytes, log_time: int, where: Path) -> None:
        self.raw.append(data)
        self.log.append(log_time)
        if len(self.raw) >= _BATCH:
            self.decode(where)

    def decode(self, where: Path) -> None:
        if not self.raw:
            return
        try:
            stamps, names, arrays = decode_joint_states(self.raw)
            counts = tuple(a.shape[1] for a in arrays)
            if self.names is not None and (names, counts) != (self.names, self.counts):
                raise ValueError("batch differs")
        except ValueError:
            raise self._explain(where) from None
        if not names:
            raise DatasetError(
                f"{where}: topic {self.topic}: the messages carry no joint names; the importer matches "
                "joints by name, so record the bag with a driver that fills JointState.name"
            )
        self.names, self.counts = names, counts
        self.parts.append((stamps, arrays))
        self.decoded += len(self.raw)
        self.raw = []

    def _explain(self, where: Path) -> DatasetError:
        """Find the first bad message of the batch; return a one-line error about it."""
        for i, data in enumerate(self.raw):
            k = self.decoded + i
            try:
                msg = decode_joint_state(data)
            except ValueError as exc:
                return DatasetError(f"{where}: topic {self.topic}: message {k} is not a JointState ({exc}); "
                                    "the bag is damaged, copy or record it again")
            counts = (len(msg.position), len(msg.velocity), len(msg.effort))
            if self.names is None:
                self.names, self.counts = msg.names, counts
            if msg.names != self.names or counts != self.counts:
                return DatasetError(
                    f"{where}: topic {self.topic}: message {k} names joints {list(msg.names)} with "
                    f"{list(counts)} values, message 0 names {list(self.names)} with {list(self.counts)}; "
                    "the importer needs one joint list per topic (split the bag per joint set)"
                )
        return DatasetError(f"{where}: topic {self.topic}: undecodable messages; the bag is damaged")

    def result(self) -> BagTopic:
        assert self.names is not None and self.counts is not None
        log = np.asarray(self.log, dtype=np.int64)
        stamps = np.concatenate([s for s, _ in self.parts])
        arrays = [np.concatenate([a[k] for _, a in self.parts]) for k in range(3)]
        order = np.argsort(log, kind="stable")
        return BagTopic(self.topic, log[order], stamps[order], self.names, *(a[order] for a in arrays))


def _check_float64(file: Path, topic: str, schema: Schema) -> None:
    """Refuse a JointState whose schema declares other than ``float64[]`` values (not damage: another message)."""
    import re

    text = bytes(schema.data or b"").decode("utf-8", errors="replace")
    for line in text.splitlines():
        m = re.match(r"\s*(\w+)\[\]\s+(position|velocity|effort)\b", line)
        if m and m.group(1) != "float64":
            raise DatasetError(
                f"{file}: topic {topic} declares {m.group(1)}[] {m.group(2)} in its JointState definition; the standard "
                f"{JOINT_STATE} (float64[] position, velocity, effort) is expected; convert the bag to it, or export "
                "the log as CSV and import that")


def _read_file(file: Path, collectors: dict[str, _Collector], types: dict[str, str]) -> None:
    """Feed the messages of the requested topics in one .mcap file to their collectors."""
    _check_head(file)
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    count = 0
    try:
        with open(file, "rb") as stream:
            for record in StreamReader(stream, skip_magic=False, emit_chunks=False, validate_crcs=True).records:
                if isinstance(record, Message):
                    channel = channels.get(record.channel_id)
                    if channel is not None and channel.topic in collectors:
                        collectors[channel.topic].add(record.data, record.log_time, file)
                        count += 1
                elif isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                    schema = schemas.get(record.schema_id)
                    types[record.topic] = schema.name if schema else "?"
                    if record.topic in collectors and (
                        types[record.topic] != JOINT_STATE or record.message_encoding != "cdr"
                    ):
                        raise DatasetError(
                            f"{file}: topic {record.topic} holds {types[record.topic]} in "
                            f"{record.message_encoding!r}; expected {JOINT_STATE} in 'cdr'; pick another --topic"
                        )
                    if record.topic in collectors and schema is not None:
                        _check_float64(file, record.topic, schema)
    except EndOfFile:
        raise DatasetError(
            f"{file}: the file is truncated ({count} whole messages of the requested topics before "
            "the cut); copy it again, or repair it with `mcap recover` and import the result"
        ) from None
    except DatasetError:
        raise
    except Exception as exc:  # McapError, struct errors, CRC mismatches, decompression: damage
        raise DatasetError(
            f"{file}: damaged MCAP data ({type(exc).__name__}: {exc}); copy or record it again"
        ) from None


def read_joint_state_topics(path: str | os.PathLike[str], topics: Sequence[str]) -> BagContents:
    """Read JointState topics from a ROS 2 bag in MCAP format.

    Args:
        path: a bag directory (``metadata.yaml`` + ``.mcap`` files) or one ``.mcap`` file.
        topics: the JointState topics to read, e.g. ``["/joint_states"]``.

    Returns:
        The bag's files and topic types and, per requested topic, its messages in log-time
        order (arrays as logged, no unit conversion).

    Raises:
        DatasetError: see the module docstring; the message names the file or topic.
    """
    path = Path(path)
    files = bag_files(path)
    collectors = {topic: _Collector(topic) for topic in topics}
    types: dict[str, str] = {}
    for file in files:
        _read_file(file, collectors, types)
    out: dict[str, BagTopic] = {}
    joint_topics = sorted(t for t, k in types.items() if k == JOINT_STATE)
    for topic, collector in collectors.items():
        if topic not in types:
            raise DatasetError(
                f"{path}: no topic {topic} in the bag; its JointState topics are {joint_topics}; "
                "choose one with --topic (or --current-from)"
            )
        collector.decode(path)
        if collector.names is None:
            raise DatasetError(f"{path}: topic {topic} has no messages; record it, or choose another of {joint_topics}")
        out[topic] = collector.result()
    return BagContents(path, files, dict(sorted(types.items())), out)
