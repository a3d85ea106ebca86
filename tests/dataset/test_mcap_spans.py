"""A dataset MCAP file decoded in byte spans (sysid.dataset.mcap_spans): the parts, one after the
other, are the whole file's samples bit for bit; files that cannot be cut are not."""

from __future__ import annotations

import numpy as np
import pytest

from sysid.dataset import iter_dataset_chunks
from sysid.dataset.mcap_spans import MIN_CHUNKS_PER_SPAN, MIN_SPAN_BYTES, chunk_offsets, iter_span, spans
from sysid.errors import DatasetError

from tests.helpers import recorded_log


@pytest.fixture(scope="module")
def log_1khz(ever6, tmp_path_factory):
    """4 s at 1 kHz as a recorder writes it: a chunk every 0.25 s of log time, 16 chunks."""
    return recorded_log(ever6, tmp_path_factory.mktemp("spans") / "log.mcap")


def _channels(blocks) -> dict[str, np.ndarray]:
    names = ("t", "q", "dq", "tau", "current")
    return {n: np.concatenate([getattr(b, n) for b in blocks]) for n in names}


@pytest.mark.parametrize("parts", [2, 3])
def test_the_spans_one_after_the_other_are_the_whole_file(log_1khz, parts):
    offsets = chunk_offsets(log_1khz)
    assert len(offsets) >= parts * MIN_CHUNKS_PER_SPAN
    cut = spans(log_1khz, parts, min_bytes=0)
    assert len(cut) == parts and cut[-1][1] is None
    assert all(a in offsets for a, _ in cut) and all(b == a2 for (_, b), (a2, _) in zip(cut, cut[1:]))
    whole = list(iter_dataset_chunks(log_1khz, 700))
    pieces = [list(iter_span(log_1khz, 700, a, b)) for a, b in cut]
    assert all(len(p) for p in pieces)  # every span holds samples
    got, want = _channels([b for p in pieces for b in p]), _channels(whole)
    for name in want:
        assert np.array_equal(got[name], want[name]), name
    assert all(b.metadata == whole[0].metadata and b.names == whole[0].names for p in pieces for b in p)


def test_a_truncated_or_short_file_is_not_cut(log_1khz, tmp_path):
    data = log_1khz.read_bytes()
    cut_file = tmp_path / "cut.mcap"
    cut_file.write_bytes(data[: len(data) * 2 // 3])  # no footer: its reading warns of what it recovered
    assert chunk_offsets(cut_file) == [] and spans(cut_file, 2, min_bytes=0) == []
    assert spans(log_1khz, 1, min_bytes=0) == []  # one part: nothing to cut
    many = spans(log_1khz, 64, min_bytes=0)
    assert many and len(many) <= len(chunk_offsets(log_1khz)) // MIN_CHUNKS_PER_SPAN
    # 1.6 MB: parts of less than MIN_SPAN_BYTES would cost more to start than they save
    assert log_1khz.stat().st_size < 2 * MIN_SPAN_BYTES and spans(log_1khz, 2) == []
    not_mcap = tmp_path / "x.mcap"
    not_mcap.write_bytes(b"not an mcap file at all")
    assert chunk_offsets(not_mcap) == []


def test_a_span_without_whole_samples_is_refused(log_1khz):
    offsets = chunk_offsets(log_1khz)
    with pytest.raises(DatasetError, match="whole samples"):
        list(iter_span(log_1khz, 700, offsets[2], offsets[2]))  # an empty span
