"""Benchmark: what ``sysid fit --delay auto`` costs and gives (``python -m pytest -m benchmark -s
tests/benchmarks/test_bench_delay.py``; ``python -m tests.delay_table cost|kinova KIND`` prints the same).

The cost is a ratio against the default fit (``--delay off``) of the same log in the same run,
interleaved, the smaller of two each; the real logs' held-out errors are those of
:mod:`tests.kinova_grid` (validation runs never seen by either choice).
"""

from __future__ import annotations

import pytest

from tests.delay_table import cost, kinova
from tests.kinova import real_dir

pytestmark = pytest.mark.benchmark


def test_auto_delay_costs_at_most_half_a_default_fit():
    best = cost(repeats=2)
    # measured 0.89-1.41 (ever6, 60 s at 1 kHz, a 2-core machine at load average 4): 3 more scoring passes here
    assert best["auto"] <= 1.5 * best["off"]


@pytest.mark.skipif(real_dir() is None, reason="real Kinova logs not found: put shared/real beside the repository "
                                               "or set SYSID_REAL_DIR")
@pytest.mark.parametrize("kind", ["current", "sensor"])
def test_auto_delay_never_worsens_the_kinova_held_out_error(kind):
    off, auto = kinova(kind)
    # measured: current 34.04 % -> 33.65 % (-6 ms kept), sensor 22.37 % both (no delay kept); a kept
    # delay beat no delay on held-out training folds, so it may not lose more than 0.5 % relative
    assert auto["error"] <= 1.005 * off["error"]
