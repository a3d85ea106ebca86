"""The decoded copy of a log the choosing passes read back: the same bits, any rows, bounded reads."""

from __future__ import annotations

import numpy as np
import pytest

from sysid.errors import DatasetError, InputError
from sysid.estimation.raw_store import RawBlock, RawStore

from tests.helpers import recorded_log


def _block(rng, lo: int, m: int, n: int = 3) -> RawBlock:
    t = (lo + np.arange(m)) * 1e-3
    return RawBlock(t, rng.standard_normal((m, n)), rng.standard_normal((m, n)), rng.standard_normal((m, n)),
                    ("a", "b", "c"))


def test_rows_read_back_are_the_appended_bits_across_block_edges():
    rng = np.random.default_rng(0)
    blocks = [_block(rng, 0, 700), _block(rng, 700, 0), _block(rng, 700, 301)]
    with RawStore(("a", "b", "c")).fill(blocks) as store:
        assert store.n_samples == 1001
        whole = {k: np.concatenate([getattr(b, k) for b in blocks]) for k in ("t", "q", "dq", "tau")}
        part = store.rows(650, 760)  # across the first block's end
        for key, value in whole.items():
            assert np.array_equal(getattr(part, key), value[650:760])  # bit for bit, not to rounding
        again = list(store.blocks(400))
        assert [b.n_samples for b in again] == [400, 400, 201]
        assert np.array_equal(np.concatenate([b.tau for b in again]), whole["tau"])
        clipped = store.rows(-5, 5000)  # clipped to the log
        assert clipped.n_samples == 1001 and clipped.names == ("a", "b", "c")


def test_a_block_of_the_wrong_shape_is_refused():
    with pytest.raises(InputError, match="RawBlock.q"):
        RawBlock(np.zeros(3), np.zeros((3, 2)), np.zeros((3, 3)), np.zeros((3, 3)), ("a", "b", "c"))


def test_extend_appends_the_other_stores_rows_after_these():
    rng = np.random.default_rng(1)
    first, second = [_block(rng, 0, 500)], [_block(rng, 500, 333)]
    with RawStore(("a", "b", "c")).fill(first) as store, RawStore(("a", "b", "c")).fill(second) as more:
        store.extend(more)
        assert store.n_samples == 833
        got = store.rows(0, 833)
        for key in ("t", "q", "dq", "tau"):
            want = np.concatenate([getattr(first[0], key), getattr(second[0], key)])
            assert np.array_equal(getattr(got, key), want)
        with RawStore(("x",)) as other, pytest.raises(InputError, match="holds"):
            store.extend(other)


def _split_and_whole(robot, path, monkeypatch) -> list:
    """[(passes, statistics, store or the error raised)] of Passes.store of ``path`` with two workers,
    decoded in spans, then whole."""
    import sysid.dataset.mcap_spans as mcap_spans
    from sysid.estimation import FitSettings
    from sysid.estimation.diagnostics import LogStats
    from sysid.estimation.passes import Passes
    from sysid.regressor import Regressor

    reg = Regressor(robot)
    out = []
    for split in (True, False):
        if not split:
            monkeypatch.setattr(mcap_spans, "spans", lambda path, parts: [])
        passes, stats = Passes(FitSettings(), reg, 2), LogStats(str(path))
        try:
            out.append((passes, stats, passes.store(path, stats)))
        except DatasetError as exc:
            out.append((passes, stats, exc))
    return out


def test_a_log_decoded_in_spans_is_the_log_decoded_whole(ever6, tmp_path, monkeypatch):
    """Two workers decode a recorder's 1 kHz log in two spans: the same rows, sample time, raw count
    and statistics (the diagnostics' input) as one reading from start to end, bit for bit."""
    import sysid.dataset.mcap_spans as mcap_spans

    monkeypatch.setattr(mcap_spans, "MIN_SPAN_BYTES", 0)  # a short log, cut all the same
    path = recorded_log(ever6, tmp_path / "log.mcap")
    assert len(mcap_spans.spans(path, 2)) == 2
    (split, seen_split, one), (whole, seen_whole, other) = _split_and_whole(ever6, path, monkeypatch)
    with one, other:
        assert one.n_samples == other.n_samples == 4000
        a, b = one.rows(0, 4000), other.rows(0, 4000)
        for key in ("t", "q", "dq", "tau"):
            assert np.array_equal(getattr(a, key), getattr(b, key))
    assert split.dts == whole.dts and split.raw_samples == whole.raw_samples
    for key in ("n", "pos", "neg", "vmax", "qmin", "qmax", "tmin", "tmax"):
        assert np.array_equal(getattr(seen_split, key), getattr(seen_whole, key)), key


def test_a_span_that_fails_leaves_the_error_to_the_whole_reading(ever6, tmp_path, monkeypatch):
    """A gap in the sample times of the log's second half fails its span: the file is decoded whole
    and the error is the whole reading's, word for word."""

    def spoil(ds):
        import dataclasses

        t = ds.t.copy()
        t[3100:] += 0.005  # 5 samples missing
        return dataclasses.replace(ds, t=t)

    import sysid.dataset.mcap_spans as mcap_spans

    monkeypatch.setattr(mcap_spans, "MIN_SPAN_BYTES", 0)
    path = recorded_log(ever6, tmp_path / "bad.mcap", tamper=spoil)
    assert len(mcap_spans.spans(path, 2)) == 2
    (_, _, split), (_, _, whole) = _split_and_whole(ever6, path, monkeypatch)
    assert isinstance(split, DatasetError) and isinstance(whole, DatasetError)
    assert str(split) == str(whole) and "not uniform" in str(split), str(split)


def test_files_decoded_in_a_worker_meanwhile_are_the_files_decoded_here(ever6, tmp_path):
    """Passes.decoding: the stores a forked worker fills (made here, before the fork) hold the rows,
    sample time, raw count and statistics Passes.store gives in this process; the warning a
    truncated file's reading raises in the worker is raised here; a file that fails raises at
    result(), and leaving unread closes the stores."""
    import warnings

    from sysid.errors import DatasetWarning
    from sysid.estimation import FitSettings
    from sysid.estimation.diagnostics import LogStats
    from sysid.estimation.passes import Passes
    from sysid.regressor import Regressor

    whole = recorded_log(ever6, tmp_path / "whole.mcap", seconds=2.0)
    data = whole.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) * 3 // 4])  # truncated: its reading recovers a prefix, and warns
    reg = Regressor(ever6)
    here = Passes(FitSettings(), reg, 2)
    stats_here = [LogStats(str(p)) for p in (whole, cut)]
    with warnings.catch_warnings(record=True) as said_here:
        warnings.simplefilter("always", DatasetWarning)
        direct = [here.store(p, s) for p, s in zip((whole, cut), stats_here)]
    there = Passes(FitSettings(), reg, 2)
    stats_there = [LogStats(str(p)) for p in (whole, cut)]
    with warnings.catch_warnings(record=True) as said_there:
        warnings.simplefilter("always", DatasetWarning)
        with there.decoding([whole, cut], stats_there) as decoding:
            stores = decoding.result()
    assert [str(w.message) for w in said_there] == [str(w.message) for w in said_here] and said_here
    assert there.dts == here.dts and there.raw_samples == here.raw_samples
    for a, b, sa, sb in zip(direct, stores, stats_here, stats_there):
        assert a.n_samples == b.n_samples > 0
        ra, rb = a.rows(0, a.n_samples), b.rows(0, b.n_samples)
        assert all(np.array_equal(getattr(ra, k), getattr(rb, k)) for k in ("t", "q", "dq", "tau"))
        assert all(np.array_equal(getattr(sa, k), getattr(sb, k)) for k in ("n", "pos", "neg", "vmax", "qmin"))
        a.close()
        b.close()
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    with there.decoding([whole, empty], [LogStats("a"), LogStats("b")]) as decoding:
        with pytest.raises(DatasetError, match="empty"):
            decoding.result()
    assert all(store._file.closed for store in decoding._stores)  # closed on leaving: nothing was taken
