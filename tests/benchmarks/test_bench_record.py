"""Benchmark (issue 25): ``sysid record`` streams, so its peak RSS does not follow the duration.

Records 60 s and 600 s random designs of ever6 (all 12 joints) at 1 kHz, each in its own child
process (:func:`sysid.bench.record_memory.record_rss_pair`); about 7 minutes on the 2-core
reference machine (``SYSID_BENCH_SCALE`` shrinks both).

Run with ``nice python -m pytest -m benchmark -s -n 0 tests/benchmarks/test_bench_record.py``.
"""

from __future__ import annotations

import json

import pytest

from sysid.bench.record_memory import record_rss_pair
from sysid.bench.suite import sizes_from_env
from sysid.model.registry import DEMO_ROBOT


@pytest.mark.benchmark
def test_record_peak_rss_is_flat_in_duration(tmp_path):
    sizes = sizes_from_env(1)
    found, detail = record_rss_pair(DEMO_ROBOT, *sizes.record_s, tmp_path)
    print(json.dumps({**found, **detail}, indent=1))
    assert detail["long"]["design_s"] >= 9 * detail["short"]["design_s"] or sizes.scale != 1.0
    if sizes.scale != 1.0:  # shrunk designs: fixed costs dominate, the target applies at scale 1
        return
    assert found["record_rss_ratio"] <= 1.10  # issue 25: 600 s within 10 % of 60 s
