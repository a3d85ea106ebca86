"""Benchmark: MCAP dataset writing speed against a plain ``file.write`` floor.

Run with ``pytest -m benchmark tests/benchmarks/test_bench_mcap.py -s``. The dataset is 60 s
of a 12-joint robot at 1 kHz with the reference channels (three topics). Throughput is counted
in payload bytes: the CDR bytes of every message, before compression. The floor writes the
same number of bytes with plain ``file.write`` in 1 MiB blocks plus one fsync, in the same run
and directory. The values are random normal numbers: the worst case for compression. Only a generous sanity bound is asserted; the numbers are printed.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
import pytest

from sysid.dataset import Dataset, DatasetWriter, read_dataset, write_dataset
from sysid.dataset.ros2_schemas import joint_state_layout

N_JOINTS = 12
RATE = 1000.0  # Hz
DURATION = 60.0  # s


def _dataset() -> Dataset:
    rng = np.random.default_rng(0)
    n = int(RATE * DURATION)
    shape = (n, N_JOINTS)
    return Dataset(
        t=np.arange(n) / RATE,
        q=rng.normal(size=shape),
        dq=rng.normal(size=shape),
        current=rng.normal(size=shape),
        tau=rng.normal(size=shape),
        names=tuple(f"joint{i + 1}" for i in range(N_JOINTS)),
        metadata={"robot": "bench", "sample_time": 1.0 / RATE},
        q_ref=rng.normal(size=shape),
        dq_ref=rng.normal(size=shape),
    )


def _payload_bytes(ds: Dataset) -> int:
    names, n = ds.names, ds.n_joints
    sizes = [
        joint_state_layout(names, (n, n, n)).size,  # /joint_states
        joint_state_layout(names, (0, 0, n)).size,  # /motor_current
        joint_state_layout(names, (n, n, 0)).size,  # /reference
    ]
    return ds.n_samples * sum(sizes)


def _floor_seconds(path: Path, n_bytes: int) -> float:
    block = os.urandom(1 << 20)
    start = time.perf_counter()
    with open(path, "wb") as f:
        for _ in range(n_bytes // len(block)):
            f.write(block)
        f.write(block[: n_bytes % len(block)])
        f.flush()
        os.fsync(f.fileno())
    return time.perf_counter() - start


@pytest.mark.benchmark
def test_bench_mcap_write_throughput(tmp_path: Path) -> None:
    ds = _dataset()
    payload = _payload_bytes(ds)
    mb = payload / 1e6
    floor = min(_floor_seconds(tmp_path / "floor.bin", payload) for _ in range(3))
    results = {}
    for compression in ("zstd", "lz4", "none"):
        times = []
        for _ in range(3):  # best of three, like the floor
            start = time.perf_counter()
            path = write_dataset(ds, tmp_path / f"bench_{compression}.mcap", compression=compression)  # type: ignore[arg-type]
            times.append(time.perf_counter() - start)
        results[compression] = (min(times), path.stat().st_size / 1e6)
    start = time.perf_counter()
    back = read_dataset(tmp_path / "bench_zstd.mcap")
    read_s = time.perf_counter() - start
    assert np.array_equal(back.q, ds.q)

    # Recorder path: one append per sample, 10 s of the same data.
    n_stream = int(10 * RATE)
    start = time.perf_counter()
    with DatasetWriter(tmp_path / "stream.mcap", ds.names, ds.metadata) as writer:
        for i in range(n_stream):
            writer.append(ds.t[i], ds.q[i], ds.dq[i], ds.current[i], ds.tau[i], q_ref=ds.q_ref[i], dq_ref=ds.dq_ref[i])  # type: ignore[index]
    stream_s = time.perf_counter() - start

    print(f"\nMCAP write, {N_JOINTS} joints, {RATE:.0f} Hz, {DURATION:.0f} s, 3 topics: payload {mb:.1f} MB")
    print(f"  floor (plain file.write + fsync): {mb / floor:8.1f} MB/s")
    for compression, (seconds, size) in results.items():
        rate = mb / seconds
        print(f"  write_dataset {compression:>4}:            {rate:8.1f} MB/s  ratio to floor {rate / (mb / floor):.3f}  file {size:.1f} MB")
    print(f"  read_dataset (zstd):               {mb / read_s:8.1f} MB/s")
    per_sample = stream_s / n_stream * 1e6
    print(f"  DatasetWriter.append, 1 sample/call: {per_sample:.1f} us/sample ({1e6 / per_sample:.0f} samples/s)")
    # Sanity only: a 60 s recording must write in well under its own duration.
    assert results["zstd"][0] < DURATION
    assert per_sample < 1000.0  # keeps up with 1 kHz
