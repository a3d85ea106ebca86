"""The MCAP reader's chunk fast path: a chunk of periodic message records read as rows, the same
samples bit for bit as the record-by-record parse; any other chunk read record by record."""

from __future__ import annotations

import struct

import numpy as np
import pytest
from mcap.opcode import Opcode

from sysid.dataset import iter_dataset_chunks, read_dataset, write_dataset
from sysid.dataset.mcap_reader import _MESSAGE_HEAD, _Scan

from tests.dataset.test_chunks import assert_same, make


def _record(cid: int, payload: bytes) -> bytes:
    body = _MESSAGE_HEAD.pack(cid, 0, 0, 0) + payload
    return struct.pack("<BQ", Opcode.MESSAGE, len(body)) + body


def test_a_periodic_chunk_becomes_rows_of_each_channel():
    """Two channels alternating (6- and 3-byte payloads), four periods: one (4, bytes) array each, in order."""
    payloads = [(bytes([k, k, k, k, k, 9]), bytes([100 + k] * 3)) for k in range(4)]
    chunk = b"".join(_record(1, a) + _record(2, b) for a, b in payloads)
    scan = _Scan()
    assert scan.add_records(memoryview(chunk), 0, top=False) == len(chunk)
    (rows_a,), (rows_b,) = scan.messages[1], scan.messages[2]
    assert rows_a.shape == (4, 6) and rows_b.shape == (4, 3)
    assert [bytes(r) for r in rows_a] == [a for a, _ in payloads] and [bytes(r) for r in rows_b] == [b for _, b in payloads]


@pytest.mark.parametrize("break_at", ["length", "channel", "tail"])
def test_a_chunk_off_the_pattern_is_parsed_record_by_record(break_at):
    """A longer payload in the third period, a channel out of turn or a stray tail: no rows, and the
    record-by-record parse gives every message as its own payload."""
    records = [(1, b"aaaa"), (2, b"bb"), (1, b"cccc"), (2, b"dd"), (1, b"eeee"), (2, b"ff")]
    if break_at == "length":
        records[4] = (1, b"eeeee")
    elif break_at == "channel":
        records[3], records[2] = records[2], records[3]
    chunk = b"".join(_record(c, p) for c, p in records) + (b"\x00" if break_at == "tail" else b"")
    scan = _Scan()
    scan.add_records(memoryview(chunk), 0, top=False)
    got = {cid: [bytes(m) for m in msgs] for cid, msgs in scan.messages.items()}
    assert all(not isinstance(m, np.ndarray) for msgs in scan.messages.values() for m in msgs)
    assert got == {c: [p for cc, p in records if cc == c] for c in (1, 2)}


def test_rows_give_the_samples_the_record_by_record_parse_gives(tmp_path, monkeypatch):
    """A recorded dataset (every optional topic) read whole and streamed, with the fast path and
    without it: the same blocks, bit for bit."""
    path = write_dataset(make(9_000, q_ref=True, dq_ref=True, tau_ext_true=True), tmp_path / "run.mcap")
    taken: list[bool] = []
    real = _Scan._add_message_rows
    monkeypatch.setattr(_Scan, "_add_message_rows", lambda self, data: taken.append(real(self, data)) or taken[-1])
    fast_whole, fast_blocks = read_dataset(path), list(iter_dataset_chunks(path, 2_500))
    assert sum(taken) >= 2  # the chunks after the first (which holds the schemas and channels) as rows
    monkeypatch.setattr(_Scan, "_add_message_rows", lambda self, data: False)
    slow_whole = read_dataset(path)
    assert_same([fast_whole], slow_whole)
    assert_same(fast_blocks, slow_whole)
