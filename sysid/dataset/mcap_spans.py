"""A dataset MCAP file decoded in byte spans, each span on its own core.

:func:`~sysid.dataset.mcap_chunks.iter_dataset_chunks` decodes a file from its first record to
its last, in one process: 0.3 s of CPU per minute of a 12-joint, 1 kHz log, which a fit that
decodes the file once before its passes (:meth:`sysid.estimation.passes.Passes.store`) waits for
while its other cores idle. A file sysid wrote puts its header, metadata, schemas and channels
before the samples, and every topic of a sample in the same chunk, so its chunks split it into
parts that decode alone: :func:`spans` cuts the file at chunk records into parts of about equal
size, and :func:`iter_span` decodes one of them, reading the records before the first chunk
first. The parts' samples, one after the other, are the whole file's, bit for bit.

Only a complete file is split (its footer's magic at its end): a truncated one, whose reading
ends with a warning about what was recovered, is decoded whole. A part whose samples do not end
with its last chunk, or whose reading fails, raises a :class:`~sysid.errors.DatasetError`: the
caller decodes the file whole instead, and says what the whole reading says.
"""

from __future__ import annotations

import os
import struct
from collections.abc import Iterator
from pathlib import Path

from sysid.dataset.mcap_chunks import _CHUNK, _FOOTER, _blocks, _emit, _absorb, _read_records, _State
from sysid.dataset.mcap_reader import _MAGIC
from sysid.dataset.record import Dataset
from sysid.errors import DatasetError

__all__ = ["MIN_CHUNKS_PER_SPAN", "MIN_SPAN_BYTES", "chunk_offsets", "iter_span", "spans"]

#: A file is cut into no more parts than it has chunks over this (a part decodes at least as many).
MIN_CHUNKS_PER_SPAN = 4
#: Nor into parts smaller than this [bytes]: a worker's start and its first touches of memory cost
#: about what it saves on less (a 12 s, 1 kHz, 12-joint log, 5 MB: 45-48 ms in two spans against
#: 42 ms whole; 60 s, 25 MB: 153-160 against 175-191 ms).
MIN_SPAN_BYTES = 8 << 20
_HEAD = struct.Struct("<BQ")


def chunk_offsets(path: str | os.PathLike[str]) -> list[int]:
    """Byte offsets of the top-level chunk records of a complete MCAP file, in order (record
    headers only are read: a seek over each body); [] where the file is not a complete MCAP file
    (no magic at its start or its end, a record past its end, no footer)."""
    path = Path(path)
    out: list[int] = []
    try:
        with open(path, "rb") as stream:
            size = os.fstat(stream.fileno()).st_size
            if size < 2 * len(_MAGIC) or stream.read(len(_MAGIC)) != _MAGIC:
                return []
            stream.seek(size - len(_MAGIC))
            if stream.read(len(_MAGIC)) != _MAGIC:
                return []
            pos = len(_MAGIC)
            while pos + _HEAD.size <= size:
                stream.seek(pos)
                opcode, length = _HEAD.unpack(stream.read(_HEAD.size))
                if pos + _HEAD.size + length > size:
                    return []
                if opcode == _CHUNK:
                    out.append(pos)
                if opcode == _FOOTER:
                    return out
                pos += _HEAD.size + length
    except OSError:
        return []
    return []


def spans(path: str | os.PathLike[str], parts: int, min_bytes: int | None = None) -> list[tuple[int, int | None]]:
    """The file cut at chunk records into at most ``parts`` byte spans ``(start, stop)`` of about equal
    size (the last one's stop None: to the end), each of at least :data:`MIN_CHUNKS_PER_SPAN`
    chunks and about ``min_bytes`` (None: :data:`MIN_SPAN_BYTES`); [] where it is not cut (one part,
    too small, or a file :func:`chunk_offsets` does not split)."""
    least = MIN_SPAN_BYTES if min_bytes is None else int(min_bytes)
    end = os.path.getsize(path)
    if end < 2 * least:
        return []
    offsets = chunk_offsets(path)
    parts = min(int(parts), len(offsets) // MIN_CHUNKS_PER_SPAN, end // max(1, least))
    if parts < 2:
        return []
    first = offsets[0]
    starts = [first]
    for k in range(1, parts):
        target = first + (end - first) * k / parts
        nearest = min(offsets, key=lambda o: abs(o - target))
        if nearest > starts[-1]:
            starts.append(nearest)
    if len(starts) < 2:
        return []
    return [(a, b) for a, b in zip(starts, starts[1:])] + [(starts[-1], None)]


def iter_span(path: str | os.PathLike[str], max_samples: int, start: int, stop: int | None) -> Iterator[Dataset]:
    """The samples of the records in bytes ``[start, stop)`` of ``path`` (stop None: to the end), as
    :func:`~sysid.dataset.mcap_chunks.iter_dataset_chunks` gives them: blocks of ``max_samples``.

    Raises:
        DatasetError: the span's samples do not end with its last chunk, the file ends early, or a
            reading error (said again, as it is, when the file is decoded whole).
    """
    path = Path(path)
    state = _State(path)
    with open(path, "rb") as stream:
        for _ in _read_records(path, stream, state, start, stop):
            _absorb(state)
            _emit(state, state.declared | {"/joint_states", "/motor_current"})
            yield from _blocks(state, int(max_samples), final=False)
    if stop is None and not state.scan.complete:
        raise DatasetError(f"{path}: the file ends early")
    left = sum(len(p.stamps) for p in state.pending.values())
    if not state.emitted or left:
        raise DatasetError(f"{path}: bytes [{start}, {stop}) do not hold whole samples only")
    yield from _blocks(state, int(max_samples), final=True)
