"""Benchmark: simulated seconds per wall second of `sysid record` (ever6, log at 1 kHz).

The floor is measured in the same run: the bare pinocchio ABA calls the simulator needs
(4 RK4 stages × substeps per 1 kHz driver tick), in a plain Python loop on fixed arrays.
Everything else the recorder does (sensors, position loop, friction, reference
interpolation, MCAP writing) is the overhead over that floor.

Run with ``python -m pytest -m benchmark -s tests/benchmarks/test_bench_sim.py``.
"""

from __future__ import annotations

import json
import time

import numpy as np
import pinocchio as pin
import pytest

from sysid.acquisition import SimSettings, make_plant, record_sim, sine_trajectory
from sysid.model import load_robot

DURATION = 10.0  # simulated seconds


def _aba_floor(plant, ticks: int) -> float:
    """Wall seconds of the ABA calls of ``ticks`` driver ticks."""
    model, data = plant.truth.model, plant.truth.model.createData()
    q, v, tau = np.full(plant.n, 0.3), np.full(plant.n, 0.1), np.ones(plant.n)
    calls = ticks * 4 * plant.substeps
    start = time.perf_counter()
    for _ in range(calls):
        pin.aba(model, data, q, v, tau)
    return time.perf_counter() - start


@pytest.mark.benchmark
def test_bench_sim_ever6_1khz(tmp_path):
    robot = load_robot("ever6")
    traj = sine_trajectory(robot, DURATION, rate=100.0)
    settings = SimSettings(rate=1000.0)
    summary = record_sim(robot, traj, tmp_path / "bench.mcap", settings)
    plant = make_plant(robot, settings)
    ticks = int(DURATION * settings.plant.driver_rate) + 1
    floor_wall = min(_aba_floor(plant, ticks) for _ in range(3))
    sim_speed = summary.realtime_factor
    floor_speed = DURATION / floor_wall
    result = {
        "benchmark": "sim_ever6_log_1khz",
        "simulated_s": DURATION,
        "wall_s": summary.wall_time,
        "sim_seconds_per_wall_second": sim_speed,
        "floor_seconds_per_wall_second": floor_speed,
        "fraction_of_floor": sim_speed / floor_speed,
        "substeps": plant.substeps,
        "aba_calls_per_tick": 4 * plant.substeps,
    }
    print(json.dumps(result))
    # faster than real time with margin, so closed-loop work at 10 ms is not the bottleneck
    assert sim_speed > 2.0
    # the Python overhead around ABA stays within ~20x of the bare calls (measured ~0.1-0.15)
    assert sim_speed / floor_speed > 0.05
