"""Benchmark: what ``sysid fit --delay auto`` (the default) costs and gives (``python -m pytest -m benchmark -s
tests/benchmarks/test_bench_delay.py``; ``python -m tests.delay_table cost|kinova KIND`` prints the same).

The cost is a ratio against the fit with ``--delay off`` of the same log in the same run,
interleaved, the smaller of two each; the real logs' held-out errors are those of
:mod:`tests.kinova_grid` (validation runs never seen by either choice).
"""

from __future__ import annotations

import pytest

from tests.delay_table import cost, kinova
from tests.kinova import real_dir

pytestmark = pytest.mark.benchmark


def test_auto_delay_costs_at_most_half_a_fit_without_it():
    best = cost(repeats=2)
    # 2 more scoring passes here, 0.18-0.25 s of a 2.0-3.9 s fit in the same run (+6-11 %); the ratio of
    # interleaved runs measured 0.54-1.48 wall, 0.97-1.12 CPU with one BLAS thread (ever6, 60 s at 1 kHz,
    # a 2-core machine at load average 2-7): the bar is for a search that runs away, not for the +15 % budget
    assert best["auto"] <= 1.5 * best["off"]


@pytest.mark.skipif(real_dir() is None, reason="real Kinova logs not found: put shared/real beside the repository "
                                               "or set SYSID_REAL_DIR")
@pytest.mark.parametrize("kind", ["current", "sensor"])
def test_auto_delay_never_worsens_the_kinova_held_out_error(kind):
    off, auto = kinova(kind)
    # measured: current 30.13 %, sensor 20.38 %, both without a delay kept (the best, -10 ms, is better on
    # 2 of 3 and 1 of 2 training folds only); a kept delay would have beaten no delay on every held-out
    # training fold, so it may not lose more than 0.5 % relative
    assert auto["error"] <= 1.005 * off["error"]
