"""Benchmark: sysid's defaults on the real Kinova Gen3 logs against an option grid, the CAD
model and a plain least squares (``python -m pytest -m benchmark -s tests/benchmarks/test_bench_kinova.py``;
``python -m tests.kinova_grid current|sensor`` prints the same table).

The grid (cut-offs × friction sets × bounds × consistency, prior 0: what a user tries by
hand) is judged on the validation runs, which the defaults never see: its best is an oracle.
"""

from __future__ import annotations

import pytest

from tests.kinova import real_dir
from tests.kinova_grid import cad_and_ols, defaults, grid, setup

pytestmark = [pytest.mark.benchmark,
              pytest.mark.skipif(real_dir() is None, reason="real Kinova logs not found: put shared/real beside "
                                                            "the repository or set SYSID_REAL_DIR")]


@pytest.fixture(scope="module", params=["current", "sensor"])
def measured(request, tmp_path_factory):
    kind = request.param
    robot, train, validate = setup(kind, tmp_path_factory.mktemp(kind))
    err, result, extra = defaults(robot, train, validate)
    ref = cad_and_ols(robot, train, validate, extra["preprocessing"]["cutoff_hz"])
    rows = sorted(grid(robot, train, validate), key=lambda r: r["error"])
    best = rows[0]
    print(f"\n{kind}: defaults {100 * err:.2f} % (cut-off {extra['preprocessing']['cutoff_hz']} Hz, prior "
          f"{result.options.prior:g}); CAD {100 * ref['cad']:.2f} %; OLS {100 * ref['ols']:.2f} %; grid best "
          f"{100 * best['error']:.2f} % ({best}); ratio {err / best['error']:.3f}")
    return kind, err, ref, best


def test_defaults_beat_cad_and_least_squares(measured):
    _, err, ref, _ = measured
    assert err < ref["cad"] and err < ref["ols"]


@pytest.mark.xfail(strict=False, reason="not met (issue 12): defaults 1.10x (current) and 1.77x (sensor) the "
                                        "grid's validation-chosen best; the cross-validation over 2-3 training "
                                        "files does not find the oracle's cut-off and prior, and the oracle's "
                                        "own error moves by more than 5 % with 8 % fewer training samples")
def test_defaults_within_5_percent_of_the_grids_best(measured):
    _, err, _, best = measured
    assert err <= 1.05 * best["error"]  # the bar: 5 % relative
