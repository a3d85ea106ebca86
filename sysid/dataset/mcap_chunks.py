"""Streaming a dataset MCAP file as consecutive blocks of samples, in bounded memory.

:func:`~sysid.dataset.mcap_reader.read_dataset` reads the whole file into memory. For long
logs, :func:`iter_dataset_chunks` reads it record by record (one MCAP chunk decompressed at a
time) and yields :class:`~sysid.dataset.record.Dataset` blocks of ``max_samples`` samples
(the last one shorter), with the same names and metadata. It uses the reader's own record
parser and checks, so concatenating the blocks gives exactly what ``read_dataset`` returns,
for complete and truncated files alike, with the same :class:`DatasetWarning` at the end.

Memory is bounded by the block size plus one MCAP chunk (sysid writers close a chunk every
4096 samples, 0.25 s or 1 MiB), not by the file size: the blocks handed out are the only
references to their samples. This needs the layout sysid writes:
the ``sysid`` metadata record and the channels before the samples, samples in time order, and
every topic of a sample in the same chunk. A file that breaks these rules (not written by
sysid) raises a :class:`~sysid.errors.DatasetError` saying to use ``read_dataset``; one whose
topic is declared but never carries a message is buffered whole before its first block.
"""

from __future__ import annotations

import os
import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np

from sysid.dataset.mcap_io import TOPICS
from sysid.dataset.mcap_reader import _MAGIC, _metadata, _Scan, _topic_messages, _warn_recovered
from sysid.dataset.record import Dataset
from sysid.dataset.ros2_schemas import decode_joint_states
from sysid.errors import DatasetError, InputError
from sysid.paths import check_input

__all__ = ["iter_dataset_chunks"]

_HEAD = struct.Struct("<BQ")  # opcode, record length
_FOOTER, _CHUNK = 0x02, 0x06


@dataclass
class _Pending:
    """Decoded samples of one topic not yet handed out: stamps (P,) [ns], 3 arrays (P, n|0)."""

    names: tuple[str, ...]
    counts: tuple[int, int, int]
    stamps: np.ndarray
    arrays: list[np.ndarray]
    seen: int = 0  # messages decoded on this topic so far

    def add(self, stamps: np.ndarray, arrays: list[np.ndarray]) -> None:
        self.stamps = np.concatenate([self.stamps, stamps])
        self.arrays = [np.concatenate([a, b]) for a, b in zip(self.arrays, arrays)]
        self.seen += len(stamps)

    def take(self, t_ns: np.ndarray) -> list[np.ndarray]:
        """Remove the rows stamped ``t_ns`` (all present) and return their arrays."""
        if np.array_equal(self.stamps, t_ns):  # every row, in order (sysid's files: each chunk whole)
            out, self.stamps, self.arrays = self.arrays, self.stamps[:0], [a[:0] for a in self.arrays]
            return out
        order = np.argsort(self.stamps, kind="stable")
        rows = order[np.searchsorted(self.stamps, t_ns, sorter=order)]
        out = [a[rows] for a in self.arrays]
        keep = np.ones(len(self.stamps), dtype=bool)
        keep[rows] = False
        self.stamps = self.stamps[keep]
        self.arrays = [a[keep] for a in self.arrays]
        return out


@dataclass
class _State:
    """What the streaming pass knows so far."""

    path: Path
    scan: _Scan = field(default_factory=_Scan)
    pending: dict[str, _Pending] = field(default_factory=dict)
    declared: set[str] = field(default_factory=set)
    metadata: dict[str, Any] | None = None
    names: tuple[str, ...] | None = None
    first_ns: int = -1
    last_ns: int = -1
    emitted: int = 0
    t_blocks: list[np.ndarray] = field(default_factory=list)
    channel_blocks: list[dict[str, np.ndarray]] = field(default_factory=list)
    buffered: int = 0

    def fail(self, what: str) -> DatasetError:
        fixed = self.path.with_name(f"{self.path.name.split('.')[0]}_rewritten.mcap")
        return DatasetError(f"{self.path}: {what}, which this reader does not stream; rewrite it in the order sysid "
                            f"writes with `sysid recover {self.path} -o {fixed}` and give that file")


def _read_records(path: Path, stream: IO[bytes], state: _State, start: int | None = None,
                  stop: int | None = None) -> Iterator[None]:
    """Parse the file one top-level record at a time; yield after each one.

    With ``start``, the records before the first chunk are parsed (the header, metadata, schemas
    and channels sysid writes first), then the ones from byte ``start`` on; with ``stop``, none
    from byte ``stop`` on (:mod:`sysid.dataset.mcap_spans`)."""
    head = stream.read(len(_MAGIC))
    if not head:
        raise DatasetError(f"{path}: the file is empty (0 bytes); re-record or re-import the dataset")
    if head != _MAGIC:
        if _MAGIC.startswith(head):
            raise DatasetError(f"{path}: truncated to {len(head)} bytes, no data left; re-record it")
        raise DatasetError(
            f"{path}: not an MCAP file (starts with {head!r}); give a .mcap dataset "
            "written by sysid record or sysid import"
        )
    state.scan.end = len(_MAGIC)
    size = os.fstat(stream.fileno()).st_size
    while True:
        if stop is not None and stream.tell() >= stop:
            return
        raw = stream.read(_HEAD.size)
        if len(raw) < _HEAD.size:
            return
        opcode, length = _HEAD.unpack(raw)
        if start is not None and opcode == _CHUNK and stream.tell() - _HEAD.size < start:
            stream.seek(start)  # the head is read: on to the span
            state.scan.end, start = start, None
            continue
        if length > size - stream.tell():  # a length past the end: truncation or garbage, never a read of it
            return
        body = stream.read(length)
        if len(body) < length:
            return
        record = raw + body
        if opcode == _FOOTER:
            record += stream.read(len(_MAGIC))
        try:
            state.scan.add_records(memoryview(record), 0, top=True)
        except Exception as exc:  # the same rule as read_dataset: a whole record that fails is damage
            raise DatasetError(
                f"{path}: damaged MCAP record ({type(exc).__name__}: {exc}); the file is corrupt, "
                "re-record or re-import it"
            ) from None
        state.scan.end += _HEAD.size + length
        yield None
        if state.scan.complete:
            return


def _absorb(state: _State) -> None:
    """Decode the messages of the record just parsed into the pending buffers."""
    scan = state.scan
    topics = {c.topic for c in scan.channels.values() if c.topic in TOPICS}
    new = topics - state.declared
    if new and state.emitted:
        raise state.fail(f"topic(s) {sorted(new)} are declared after the first samples")
    state.declared |= topics
    if scan.metadata is not None and state.metadata is None and state.emitted:
        raise state.fail(f"the '{scan.metadata.get('schema')}' metadata record comes after the samples")
    by_topic = _topic_messages(state.path, scan)
    scan.messages = {}
    for topic, msgs in by_topic.items():
        try:
            stamps, names, arrays = decode_joint_states(msgs)
        except ValueError as exc:
            raise DatasetError(f"{state.path}: topic {topic}: {exc}; write one joint list per file") from None
        counts = tuple(a.shape[1] for a in arrays)
        pending = state.pending.get(topic)
        if pending is None:
            pending = _Pending(names, counts, stamps[:0], [a[:0] for a in arrays])  # type: ignore[arg-type]
            state.pending[topic] = pending
        elif names != pending.names or counts != pending.counts:
            raise DatasetError(
                f"{state.path}: topic {topic}: message {pending.seen} names joints {list(names)} with "
                f"{list(counts)} values, message 0 names {list(pending.names)} with {list(pending.counts)}; "
                "write one joint list per file"
            )
        if (stamps <= state.last_ns).any():
            raise state.fail(f"topic {topic} has a sample at or before one already read (stamps out of order)")
        pending.add(stamps, arrays)


def _check_topics(state: _State) -> None:
    """The per-topic checks of read_dataset, once the joint names are known."""
    assert state.names is not None
    names = state.names
    for topic, pending in state.pending.items():
        if sorted(pending.names) != sorted(names):
            raise DatasetError(
                f"{state.path}: topic {topic} names joints {list(pending.names)}, /joint_states names "
                f"{list(names)}; the file is inconsistent, re-record or re-import it"
            )
        carried = [c for c in TOPICS[topic] if c]
        got = [c for c, k in zip(TOPICS[topic], pending.counts) if c and k]
        complete = bool(got) if topic == "/reference" else got == carried
        if not complete or any(k not in (0, len(names)) for k in pending.counts):
            raise DatasetError(
                f"{state.path}: topic {topic} carries {got} with {list(pending.counts)} values, "
                f"expected {carried} with {len(names)} each; re-record or re-import it"
            )


def _emit(state: _State, required: set[str]) -> None:
    """Move every whole sample (stamp on every required topic) to the output buffer."""
    if not required <= set(state.pending):
        return
    js = state.pending["/joint_states"]
    if state.names is None:
        state.names = js.names
        state.metadata, joints = _metadata(state.path, state.scan)
        if joints is not None and list(state.names) != joints:
            raise DatasetError(
                f"{state.path}: /joint_states names {list(state.names)} but the metadata lists {joints}; "
                "the file is inconsistent, re-record or re-import it"
            )
    whole = js.stamps
    for topic in required:
        stamps = state.pending[topic].stamps
        if not np.array_equal(stamps, whole):  # a topic's samples all on /joint_states': nothing to match
            whole = whole[np.isin(whole, stamps)]
    if not len(whole):
        return
    for topic in required:
        stamps = state.pending[topic].stamps
        if not np.all(stamps[1:] > stamps[:-1]) and len(np.unique(stamps)) != len(stamps):
            raise DatasetError(
                f"{state.path}: topic {topic} has several messages with the same stamp; the file is "
                "inconsistent, re-record or re-import it"
            )
    _check_topics(state)
    t_ns = np.sort(whole)
    if t_ns[0] <= state.last_ns:
        raise state.fail("samples are not in time order")
    channels: dict[str, np.ndarray] = {}
    for topic in sorted(required):
        pending = state.pending[topic]
        cols = [pending.names.index(x) for x in state.names]
        for channel, values in zip(TOPICS[topic], pending.take(t_ns)):
            if channel is not None and values.shape[1]:
                channels[channel] = values[:, cols]
    if state.first_ns < 0:
        state.first_ns = int(t_ns[0])
    state.last_ns = int(t_ns[-1])
    state.emitted += len(t_ns)
    state.t_blocks.append(t_ns)
    state.channel_blocks.append(channels)
    state.buffered += len(t_ns)


def _blocks(state: _State, max_samples: int, final: bool) -> Iterator[Dataset]:
    """Yield the full blocks of buffered samples (and the rest when ``final``)."""
    if state.buffered < max_samples and not (final and state.buffered):
        return
    assert state.names is not None and state.metadata is not None
    t_all = np.concatenate(state.t_blocks)
    arrays = {c: np.concatenate([b[c] for b in state.channel_blocks]) for c in state.channel_blocks[0]}
    state.t_blocks, state.channel_blocks, state.buffered = [], [], 0
    start = 0
    while len(t_all) - start >= max_samples or (final and start < len(t_all)):
        stop = min(start + max_samples, len(t_all))
        try:
            block = Dataset(t_all[start:stop] / 1e9, names=state.names, metadata=state.metadata,
                            **{c: v[start:stop] for c, v in arrays.items()})
        except DatasetError as exc:
            raise DatasetError(f"{state.path}: {exc}") from None
        start = stop
        yield block
    if start < len(t_all):  # copies: a view would keep this whole concatenation alive with the next one
        state.t_blocks = [t_all[start:].copy()]
        state.channel_blocks = [{c: v[start:].copy() for c, v in arrays.items()}]
        state.buffered = len(t_all) - start


def iter_dataset_chunks(path: str | os.PathLike[str], max_samples: int) -> Iterator[Dataset]:
    """Read a dataset MCAP file as consecutive blocks of at most ``max_samples`` samples.

    Args:
        path: the ``.mcap`` file (or a ``.partial`` left by a killed recorder).
        max_samples: samples per block (>= 1); every block but the last has exactly this many.

    Yields:
        Datasets in time order: t (M,) [s] (not re-zeroed: the times of the whole file),
        q (M, n) [rad], dq [rad/s], current [A], tau [N·m] and the optional channels the file
        holds; the names and metadata of the file. ``np.concatenate`` over the blocks gives
        the arrays of :func:`~sysid.dataset.read_dataset` exactly.

    Raises:
        InputError: ``max_samples`` < 1.
        DatasetError: what ``read_dataset`` raises (raised when reached, possibly after some
            blocks), or a file whose layout cannot be streamed (see the module docstring).

    Warns:
        DatasetWarning: after the last block, as ``read_dataset`` does, when the file is
            truncated or samples lacking a topic were dropped.
    """
    if isinstance(max_samples, bool) or not isinstance(max_samples, (int, np.integer)) or max_samples < 1:
        raise InputError(f"max_samples: expected an integer >= 1, got {max_samples!r}; pass e.g. 10000")
    path = Path(path)
    if os.path.lexists(path) and not path.is_dir():  # a pipe or device: refused before it is opened (it may block)
        check_input(path, what="dataset", error=DatasetError)
    try:
        stream = open(path, "rb")
    except FileNotFoundError:
        raise DatasetError(f"{path}: no such file; check the path (record or import a dataset first)") from None
    except OSError as exc:
        raise DatasetError(f"{path}: cannot read the file ({exc.strerror}); give a readable .mcap file") from None
    state = _State(path)
    with stream:
        size = os.fstat(stream.fileno()).st_size
        for _ in _read_records(path, stream, state):
            _absorb(state)
            _emit(state, state.declared | {"/joint_states", "/motor_current"})
            yield from _blocks(state, int(max_samples), final=False)
    cut = "" if state.scan.complete else f" (the file is truncated after byte {state.scan.end} of {size})"
    have = {t for t, p in state.pending.items() if p.seen}
    for required in ("/joint_states", "/motor_current"):
        if required not in have:
            found = sorted({c.topic for c in state.scan.channels.values()})
            raise DatasetError(
                f"{path}: no {required} samples{cut}; topics found: {found}; expected a sysid "
                "dataset (convert other bags with sysid import)"
            )
    if not state.emitted:  # a declared topic never carried a message: read_dataset ignores it
        _emit(state, have)
    if not state.emitted:
        raise DatasetError(f"{path}: no whole sample (stamp on every topic){cut}; re-record or re-import it")
    yield from _blocks(state, int(max_samples), final=True)
    dropped = len(state.pending["/joint_states"].stamps)
    if cut or dropped:
        _warn_recovered(path, state.emitted, state.first_ns / 1e9, state.last_ns / 1e9, cut, dropped)
