"""One start of the optimiser (sysid.excitation.nlp) and the multi-start: block rows, determinism, safety."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sysid.errors import InputError
from sysid.excitation import Timing, check_limits, design_excitation
from sysid.excitation.nlp import _BETA, _Blocks
from sysid.model import load_robot


@settings(max_examples=30, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10_000), m=st.integers(9, 40), size=st.integers(1, 9))
def test_block_rows_bound_the_largest_use_and_have_exact_gradients(seed, m, size):
    rng = np.random.default_rng(seed)
    runs, n_x = 3, 4
    jac = rng.standard_normal((runs * m, n_x))
    x = rng.standard_normal(n_x)
    offset = rng.uniform(0.0, 1.0, runs * m)
    blocks = _Blocks(m, size)
    value, grad = blocks.reduce(offset - jac @ x * 0.01, -0.01 * jac)  # rows c(x) = offset - 0.01·J·x
    c = offset - jac @ x * 0.01
    for b, start in enumerate(np.concatenate([r * m + np.arange(0, m, size) for r in range(runs)])):
        stop = min(start + size, (start // m + 1) * m)
        worst = float(np.min(c[start:stop]))
        # a soft maximum of the block's use 1 - c: conservative, by at most log(size)/β
        assert worst - math.log(stop - start) / _BETA - 1e-12 <= value[b] <= worst + 1e-12
    h, d = 1e-7, rng.standard_normal(n_x)
    plus = blocks.reduce(offset - jac @ (x + h * d) * 0.01, -0.01 * jac)[0]
    minus = blocks.reduce(offset - jac @ (x - h * d) * 0.01, -0.01 * jac)[0]
    # central differences of a smooth log-sum-exp: truncation ~h²·β², round-off ~1e-16/h
    np.testing.assert_allclose(grad @ d, (plus - minus) / (2 * h), rtol=1e-5, atol=1e-7)


def _tiny(workers: int):
    robot = load_robot("ever6", joints=["r_joint1", "r_joint4"])
    result = design_excitation(robot, "optimized", periods=1, rate=50.0, max_iter=4, starts=2, workers=workers,
                               time_limit_s=600.0, clearance=None)
    return robot, result


def test_design_is_bit_identical_across_runs_and_worker_counts():
    robot, one = _tiny(workers=1)
    _, two = _tiny(workers=2)
    assert one.optimization.starts == 2 and not one.optimization.hit_time_limit
    # the same seeds, iteration limits and one BLAS thread per start: the same bits, in one process
    # or in two (two runs of the same design; the benchmark repeats the full-size one)
    assert np.array_equal(one.series.vector(), two.series.vector())
    assert one.quality.condition_number == two.quality.condition_number
    assert check_limits(robot, two.trajectory).ok
    report = two.optimization
    assert report.final.condition_number < report.initial.condition_number
    assert len(report.start_condition_numbers) == 2
    assert min(report.start_condition_numbers) == report.start_condition_numbers[report.chosen_start]


def test_option_checks_and_a_single_start():
    from sysid.excitation.optimize import OptimizationOptions

    with pytest.raises(InputError, match="starts"):
        OptimizationOptions(starts=0)
    with pytest.raises(InputError, match="polish_sharpness"):
        OptimizationOptions(polish_sharpness=6.0)
    robot = load_robot("ever6", joints=["r_joint1", "r_joint4"])
    result = design_excitation(robot, "optimized", periods=1, rate=50.0, max_iter=3, starts=1, time_limit_s=600.0,
                               clearance=None)
    assert result.optimization.starts == 1 and result.optimization.iterations <= 6  # 3 + a polish of at most 3
    assert result.limits.ok and Timing(1.57, 1, None, 50.0).duration == result.timing.duration
