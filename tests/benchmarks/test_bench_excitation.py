"""Benchmark: how fast the excitation optimiser gets where, for ever6 and for 6-DOF arms.

Run with ``pytest -m benchmark tests/benchmarks/test_bench_excitation.py -s``.

* ``test_bench_excitation_optimisation``: each case runs ``design_excitation(robot, "optimized")``
  with the default 60 s cap (``SYSID_BENCH_EXCITE_S`` overrides it) and prints: set-up time,
  solver iterations and time per iteration, the condition number at the start and at the end, and
  when the chosen start first got within 2x and 1.1x of its final surrogate objective. The floor,
  measured in the same run, is one numeric evaluation of the stacked regressor on the
  optimisation grid with pinocchio (``Regressor.stacked``); the ratio says what one iteration
  costs in such evaluations (objective, gradient, torque Jacobian and SLSQP's own algebra; the
  starts run in parallel, so it is a wall-time ratio). Only that the optimiser improved is asserted.
* Issue 16's two figures: ever6's paper joints to κ <= 4 within 10 s of wall time, bit-identical
  in two runs (the smaller of the two wall times counts: the other helpers' load on a shared
  machine only slows a run down); all 12 joints below the paper preset's κ within 60 s. The load
  average is printed with them.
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
from sysid.threads import blas_threads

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
    print(f"  set-up {report.build_s:.2f} s, starts {report.solve_s:.1f} s for {report.iterations} iterations "
          f"({per_iteration * 1e3:.0f} ms each = {per_iteration / floor:.0f}x the floor of {floor * 1e3:.1f} ms), "
          f"total {report.total_s:.1f} s, {report.status}")
    print(f"  condition number {report.initial.condition_number:.4g} ({result.started_from}) -> "
          f"{report.final.condition_number:.4g}; log det {report.initial.log_det:.4g} -> {report.final.log_det:.4g}")
    print(f"  within 2x of the final surrogate after {_first_time_within(report, 2.0):.1f} s, "
          f"within 1.1x after {_first_time_within(report, 1.1):.1f} s")
    assert result.limits.ok
    assert report.final.condition_number < report.initial.condition_number


def _load() -> str:
    return " ".join(f"{v:.2f}" for v in os.getloadavg()) if hasattr(os, "getloadavg") else "n/a"


def _timed_design(robot, **kwargs):
    start, before = time.perf_counter(), os.times()
    result = design_excitation(robot, "optimized", **kwargs)
    after = os.times()
    cpu = sum(getattr(after, k) - getattr(before, k) for k in ("user", "system", "children_user", "children_system"))
    return result, time.perf_counter() - start, cpu


def _objective_floor_s(robot, result) -> float:
    """Median time of one objective + exact gradient on the optimisation grid (the compiled kernels)."""
    from sysid.excitation.compiled_criterion import compiled_criterion, objective_and_gradient
    from sysid.regressor import base_parameters

    t, w = optimization_grid(result.timing, result.series.n_harmonics, 24)
    bases = trajectory_basis(result.timing, result.series.n_harmonics, t)
    reg = Regressor(robot)
    kernels = compiled_criterion(reg, base_parameters(reg))
    x = result.series.vector().reshape(-1)
    times = []
    with blas_threads(1):  # as the optimiser runs it
        for _ in range(20):
            start = time.perf_counter()
            objective_and_gradient(kernels, bases, w, x, 12.0)
            times.append(time.perf_counter() - start)
    return float(np.median(times))


@pytest.mark.benchmark
def test_bench_ever6_paper_joints_in_seconds():
    """Issue 16: ever6's paper joints to κ <= 4 within 10 s of wall time on 2 cores, bit-identical twice.

    Two designs with the defaults (2 starts in as many processes as usable cores, 60 + 30
    iterations each) in the same run: κ, wall and CPU time of each, the ratio of the wall time to
    the 10 s target, the load, and the floor: one objective + gradient evaluation.
    """
    robot = load_robot("ever6")
    paper = design_excitation(robot, "paper").quality.condition_number
    first, wall_1, cpu_1 = _timed_design(robot)
    second, wall_2, cpu_2 = _timed_design(robot)
    floor = _objective_floor_s(robot, first)
    report = first.optimization
    print(f"\never6 paper joints ({robot.dof}), {os.cpu_count()} CPUs, load {_load()}: paper κ {paper:.4g} -> "
          f"{first.quality.condition_number:.4g} ({report.iterations} iterations, {report.starts} starts, "
          f"{report.status})")
    print(f"  wall {wall_1:.2f} s and {wall_2:.2f} s (ratio to the 10 s target {wall_1 / 10:.2f}, {wall_2 / 10:.2f}); "
          f"CPU (this process and its workers) {cpu_1:.2f} s, {cpu_2:.2f} s; set-up {report.build_s:.2f} s, starts "
          f"{report.solve_s:.2f} s; one objective + gradient {floor * 1e3:.2f} ms "
          f"(starts = {report.solve_s / floor:.0f}x that)")
    assert np.array_equal(first.series.vector(), second.series.vector())  # bit-identical
    assert first.quality.condition_number == second.quality.condition_number
    assert first.limits.ok and first.clearance.ok
    assert first.quality.condition_number <= 4.0
    assert not report.hit_time_limit
    assert min(wall_1, wall_2) <= 10.0, f"wall {wall_1:.1f} s / {wall_2:.1f} s at load {_load()}"


@pytest.mark.benchmark
def test_bench_ever6_all_joints_beats_the_paper_preset():
    """Issue 16: all 12 joints of ever6 (random start: the paper has no values for joints 3, 5, 6)
    below the paper preset's κ (532.5, on its own joints) within 60 s, ended by the iteration
    limit (30 per start and stage for 12 joints, :func:`default_max_iter`), not by the cap: two
    runs give the same design bit for bit."""
    paper = design_excitation(load_robot("ever6"), "paper").quality.condition_number
    robot = load_robot("ever6", joints=[f"{side}_joint{i}" for side in "lr" for i in range(1, 7)])
    result, wall, cpu = _timed_design(robot, time_limit_s=60.0)
    again, wall_2, _ = _timed_design(robot, time_limit_s=60.0)
    report = result.optimization
    print(f"\never6 all joints ({robot.dof}), load {_load()}: start ({result.started_from}) κ "
          f"{report.initial.condition_number:.4g} -> {result.quality.condition_number:.4g} in {wall:.1f} s and "
          f"{wall_2:.1f} s wall ({cpu:.1f} s CPU with the workers; {report.iterations} iterations, {report.status}); "
          f"paper preset κ {paper:.4g}, "
          f"ratio {result.quality.condition_number / paper:.4f}")
    assert result.limits.ok and result.clearance.ok
    assert result.quality.condition_number < paper
    assert not report.hit_time_limit and not again.optimization.hit_time_limit
    assert np.array_equal(result.series.vector(), again.series.vector())  # bit-identical
    assert max(wall, wall_2) <= 60.0


@pytest.mark.benchmark
def test_a_long_design_at_1khz_costs_at_most_twice_the_100hz_one(tmp_path):
    """``sysid excite`` of a 300 s design (12 joints) at 1 kHz in <= 2x its time at 100 Hz: the costly
    checks run on the design's 10 ms check grid, so only building, the cheap checks and writing
    the ten times more samples scale with the rate (:mod:`sysid.bench.excite_rate`)."""
    from sysid.bench.excite_rate import excite_rate_ratio
    from sysid.bench.suite import sizes_from_env

    sizes = sizes_from_env(2)
    found, detail = excite_rate_ratio("ever6", sizes.excite_s, tmp_path, sizes.repeats)
    print(found, detail, "load", os.getloadavg())
    if sizes.scale != 1.0:  # shrunk designs: start-up dominates, the target applies at scale 1
        return
    assert found["excite_1khz_over_100hz"] <= 2.0
