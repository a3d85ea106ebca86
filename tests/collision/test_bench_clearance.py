"""The clearance bench entry: its figures are there and consistent (timing targets are benchmarks)."""

from __future__ import annotations

import math

import pytest

from sysid.bench.clearance import clearance_bench


def test_clearance_bench_reports_a_ratio_and_its_parts():
    found, detail = clearance_bench(1.0, 1)
    ratio = found["clearance_ratio"]
    assert math.isfinite(ratio) and ratio > 0
    assert detail["samples"] == 100 and detail["pairs"] == 72
    assert ratio == pytest.approx(detail["check_us_per_sample"] / detail["bare_coal_us_per_sample"])


@pytest.mark.benchmark
def test_clearance_cost_within_1_5_of_bare_coal():
    found, detail = clearance_bench(20.0, 3)
    print(f"clearance check {detail['check_us_per_sample']:.1f} us/sample, bare coal "
          f"{detail['bare_coal_us_per_sample']:.1f} us/sample, ratio {found['clearance_ratio']:.3f}")
    assert found["clearance_ratio"] <= 1.5  # issue 17's target
