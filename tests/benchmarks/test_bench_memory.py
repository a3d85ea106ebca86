"""Benchmark (issue 16): peak RSS of a default 12-joint, 1 kHz fit, and its growth with the log's length.

Both fits run in this test, one after the other, each in its own child process
(:func:`sysid.bench.memory.run_child`): a 1 h log, then a 4 h one (``SYSID_BENCH_SCALE``
shrinks both). Takes about 10 minutes on the 2-core reference machine and writes a 5.8 GB
log into the test's temporary folder.

Run with ``nice python -m pytest -m benchmark -s -n 0 tests/benchmarks/test_bench_memory.py``.
"""

from __future__ import annotations

import json

import pytest

from sysid.bench.suite import fit_peak_memory, sizes_from_env
from sysid.model import load_robot
from sysid.model.registry import DEMO_ROBOT


@pytest.mark.benchmark
def test_fit_peak_rss_is_bounded_and_flat_in_log_length(tmp_path):
    sizes = sizes_from_env(1)
    found, detail = fit_peak_memory(load_robot(DEMO_ROBOT, joints=[]), sizes.memory_s, sizes.memory_long_s, tmp_path)
    print(json.dumps({**found, **detail}, indent=1))
    if sizes.scale != 1.0:  # shrunk logs: fixed costs dominate, the targets apply at scale 1
        return
    assert found["fit_1h_peak_rss_mb"] <= 300.0  # issue 16
    assert found["fit_rss_growth_ratio"] <= 1.10  # issue 16: 1 h and 4 h within 10 %
