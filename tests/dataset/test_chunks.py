"""iter_dataset_chunks: blocks that concatenate to read_dataset exactly, in bounded memory."""

from __future__ import annotations

import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from sysid.dataset import Dataset, DatasetWriter, iter_dataset_chunks, read_dataset, write_dataset
from sysid.errors import DatasetError, DatasetWarning, InputError

NAMES = ("j1", "j2", "j3")


def make(n: int, names: tuple[str, ...] = NAMES, seed: int = 0, **optional: bool) -> Dataset:
    rng = np.random.default_rng(seed)
    shape = (n, len(names))
    extra = {c: rng.normal(size=shape) for c, on in optional.items() if on}
    return Dataset(1.25 + np.arange(n) * 0.001, rng.normal(size=shape), rng.normal(size=shape),
                   rng.normal(size=shape), rng.normal(size=shape), names=names,
                   metadata={"robot": "test", "seed": seed}, **extra)


def assert_same(blocks: list[Dataset], ref: Dataset) -> None:
    """The blocks concatenate to ``ref`` bit for bit, with its names and metadata."""
    assert all(b.names == ref.names and b.metadata == ref.metadata for b in blocks)
    assert all(b.channels == ref.channels for b in blocks)
    np.testing.assert_array_equal(np.concatenate([b.t for b in blocks]), ref.t)
    for channel in ref.channels:
        np.testing.assert_array_equal(np.concatenate([getattr(b, channel) for b in blocks]), getattr(ref, channel))


@pytest.mark.parametrize("max_samples", [1, 7, 1000, 4096, 9999, 10_000, 50_000])
def test_chunks_concatenate_to_read_dataset(tmp_path: Path, max_samples: int) -> None:
    path = write_dataset(make(10_000, q_ref=True, dq_ref=True), tmp_path / "run.mcap")
    blocks = list(iter_dataset_chunks(path, max_samples))
    assert [b.n_samples for b in blocks[:-1]] == [max_samples] * (len(blocks) - 1)
    assert 0 < blocks[-1].n_samples <= max_samples
    assert_same(blocks, read_dataset(path))


def test_streamed_recording_and_its_partial_file(tmp_path: Path) -> None:
    ds = make(3000, tau_ext_true=True, seed=1)
    path = tmp_path / "rec.mcap"
    with DatasetWriter(path, ds.names, ds.metadata, flush_period=0.05) as writer:  # chunks of 50 samples
        for start in range(0, ds.n_samples, 37):
            sl = slice(start, start + 37)
            writer.append(ds.t[sl], ds.q[sl], ds.dq[sl], ds.current[sl], ds.tau[sl], tau_ext_true=ds.tau_ext_true[sl])
    assert_same(list(iter_dataset_chunks(path, 128)), read_dataset(path))
    data = path.read_bytes()
    for cut in (len(data) // 3, len(data) - 100):
        part = tmp_path / "rec.mcap.partial"
        part.write_bytes(data[:cut])
        with warnings.catch_warnings(record=True) as ref_warn:
            warnings.simplefilter("always")
            ref = read_dataset(part)
        with warnings.catch_warnings(record=True) as got_warn:
            warnings.simplefilter("always")
            blocks = list(iter_dataset_chunks(part, 500))
        assert_same(blocks, ref)
        assert [str(w.message) for w in got_warn] == [str(w.message) for w in ref_warn]
        assert all(issubclass(w.category, DatasetWarning) for w in got_warn) and got_warn


_RSS_PROBE = """
import sys
from sysid.dataset import iter_dataset_chunks, read_dataset

def status(key):
    return next(int(line.split()[1]) * 1024 for line in open("/proc/self/status") if line.startswith(key))

def peak_above_now(run):
    open("/proc/self/clear_refs", "w").write("5")  # reset the high-water mark VmHWM to VmRSS
    now = status("VmRSS:")
    run()
    return status("VmHWM:") - now

for block in iter_dataset_chunks(sys.argv[2], 2000):  # warm up imports and allocator on a small file
    pass
count = []
streamed = peak_above_now(lambda: count.append(sum(b.n_samples for b in iter_dataset_chunks(sys.argv[1], 2000))))
whole = peak_above_now(lambda: read_dataset(sys.argv[1]))
print(count[0], streamed, whole)
"""


def test_memory_is_bounded_by_the_block_not_the_file(tmp_path: Path) -> None:
    try:
        Path("/proc/self/clear_refs").open("w").write("5")
    except OSError:
        pytest.skip("needs Linux /proc/self/clear_refs to reset the peak RSS")
    names = tuple(f"joint{k}" for k in range(6))
    big = write_dataset(make(150_000, names, seed=2), tmp_path / "long.mcap", compression="none")
    small = write_dataset(make(5000, names, seed=2), tmp_path / "small.mcap", compression="none")
    # Peak RSS above the current RSS, in a fresh process (tracemalloc would trace every message
    # and take ~10 s).
    out = subprocess.run([sys.executable, "-c", _RSS_PROBE, str(big), str(small)], capture_output=True,
                         text=True, check=True, timeout=120)
    n, streamed, whole = (int(x) for x in out.stdout.split())
    size = big.stat().st_size  # 76 MB: 150k samples x 2 messages of 6 joints
    assert n == 150_000
    # Streaming holds one 4096-sample MCAP chunk (~2 MB here) and a 2000-sample block plus their
    # decoded copies: measured 10-11 MB. 16 MB is a fifth of the file; read_dataset holds the file
    # and every array (measured ~300 MB), necessarily more than the file size.
    assert streamed < 16e6 < size / 4 < whole / 4, (streamed, size, whole)


def test_bad_inputs_match_read_dataset(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="max_samples"):
        next(iter_dataset_chunks(tmp_path / "x.mcap", 0))
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    with pytest.raises(DatasetError, match=r"empty\.mcap: the file is empty"):
        next(iter_dataset_chunks(empty, 10))
    with pytest.raises(DatasetError, match="no such file"):
        next(iter_dataset_chunks(tmp_path / "absent.mcap", 10))
    text = tmp_path / "text.mcap"
    text.write_text("t,q\n0,1\n")
    with pytest.raises(DatasetError, match="not an MCAP file"):
        next(iter_dataset_chunks(text, 10))
