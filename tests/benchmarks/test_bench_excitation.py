"""Benchmark: how fast the excitation optimiser gets where, for ever6 and for 6-DOF arms.

Run with ``pytest -m benchmark tests/benchmarks/test_bench_excitation.py -s``. Each case runs
``design_excitation(robot, "optimized")`` with the default 60 s budget (``SYSID_BENCH_EXCITE_S``
overrides it) and prints: set-up time, IPOPT iterations and time per iteration, the
condition number at the start and at the end, and when the run first got within 2x and 1.1x
of its final surrogate objective. The floor, measured in the same run, is one numeric
evaluation of the stacked regressor on the optimisation grid with pinocchio
(``Regressor.stacked``); the ratio says what one IPOPT iteration costs in such evaluations
(it includes the gradient, the torque constraints' Jacobian and IPOPT's own linear algebra).
Only that the optimiser improved on its start is asserted; the numbers are printed.
"""

from __future__ import annotations

import math
import os
import time

import numpy as np
import pytest

from sysid.excitation import design_excitation
from sysid.excitation.optimize import optimization_grid
from sysid.excitation.window import trajectory_basis
from sysid.model import load_robot, robot_from_urdf
from sysid.regressor import Regressor

from tests.helpers import random_chain_urdf

BUDGET_S = float(os.environ.get("SYSID_BENCH_EXCITE_S", "60"))


def _random_arm(tmp_path):
    """A random 6-DOF serial URDF with a motors file (acceleration limits the URDF cannot give)."""
    motors = tmp_path / "motors.yaml"
    motors.write_text("defaults: {gear_ratio: 100, torque_constant: 0.05, limits: {acceleration: 20.0}}\n")
    urdf = tmp_path / "random6.urdf"
    urdf.write_text(random_chain_urdf(6, seed=42))
    return robot_from_urdf(urdf, motors)


CASES = {
    "ever6 (default joints, paper start)": lambda tmp: load_robot("ever6"),
    "ever6 right arm 6 DOF (random start)": lambda tmp: load_robot(
        "ever6", joints=[f"r_joint{i}" for i in range(1, 7)]),
    "random 6-DOF URDF (random start)": _random_arm,
}


def _floor_s(robot, result) -> float:
    """Median time of one pinocchio evaluation of the stacked regressor on the optimisation grid."""
    t, _ = optimization_grid(result.timing, result.series.n_harmonics, 24)
    bq, bdq, bddq = trajectory_basis(result.timing, result.series.n_harmonics, t)
    c = result.series.vector().T
    reg = Regressor(robot)
    times = []
    for _ in range(5):
        start = time.perf_counter()
        reg.stacked(bq @ c, bdq @ c, bddq @ c)
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def _first_time_within(report, factor: float) -> float:
    best = min(report.objective_history)
    for value, at in zip(report.objective_history, report.history_times_s):
        if value <= best + math.log(factor):
            return at
    return math.nan


@pytest.mark.benchmark
@pytest.mark.parametrize("case", sorted(CASES))
def test_bench_excitation_optimisation(case, tmp_path):
    robot = CASES[case](tmp_path)
    result = design_excitation(robot, "optimized", time_limit_s=BUDGET_S)
    report = result.optimization
    floor = _floor_s(robot, result)
    per_iteration = report.solve_s / max(report.iterations, 1)
    print(f"\n{case}: {robot.dof} joints, {report.n_variables} variables, "
          f"grid {report.n_grid} samples, budget {BUDGET_S:g} s, {os.cpu_count()} CPUs")
    print(f"  set-up {report.build_s:.2f} s, IPOPT {report.solve_s:.1f} s for {report.iterations} iterations "
          f"({per_iteration * 1e3:.0f} ms each = {per_iteration / floor:.0f}x the floor of {floor * 1e3:.1f} ms), "
          f"total {report.total_s:.1f} s, {report.status}")
    print(f"  condition number {report.initial.condition_number:.4g} ({result.started_from}) -> "
          f"{report.final.condition_number:.4g}; log det {report.initial.log_det:.4g} -> {report.final.log_det:.4g}")
    print(f"  within 2x of the final surrogate after {_first_time_within(report, 2.0):.1f} s, "
          f"within 1.1x after {_first_time_within(report, 1.1):.1f} s")
    assert result.limits.ok
    assert report.final.condition_number < report.initial.condition_number
