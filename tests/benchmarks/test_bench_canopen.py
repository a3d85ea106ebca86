"""Benchmark: a rehearsal on 12 emulated CiA 402 drives (ever6's two arms) at 100 Hz runs at least at real time;
the 1 kHz figure is printed.

The floor, measured in the same run, is `sysid record` of the same trajectory on the same simulated plant
(12 joints, 1 kHz driver ticks): the rehearsal adds python-canopen's nodes, python-can's virtual bus, the
PDOs of every period (SYNC, two RPDOs and two TPDOs per drive) and their MCAP channel. The best of two runs
counts (the other sessions' load on a shared machine only slows a run down); the load average is printed.

The rehearsal is one thread that never sleeps, so on a core of its own its wall time is its CPU time; on the
shared 2-core machine (eight sessions) the wall clock measures the others' load. The bar is therefore checked
on CPU time (bus seconds per CPU second >= 1), and the wall-clock factor is printed beside it.

Run with ``python -m pytest -m benchmark -s tests/benchmarks/test_bench_canopen.py``.
"""

from __future__ import annotations

import json
import os
import time

import numpy as np
import pytest

pytest.importorskip("canopen")

from sysid.acquisition import SimSettings, record_sim  # noqa: E402
from sysid.model import load_robot  # noqa: E402
from sysid.model.trajectory import Trajectory  # noqa: E402
from sysid.pipeline.record_drives import RehearsalOptions, record_drives  # noqa: E402
from tests.drives_helpers import drives_for  # noqa: E402

DURATION = 6.0  # [s] of trajectory


def _twelve_joint_trajectory(robot) -> Trajectory:
    """A multi-sine (0.2 rad) about the pose nearest 0 that keeps 0.25 rad from the limits (the arms hanging,
    little holding current), at rest at both ends (smoothstep window, 1 s)."""
    t = np.arange(0.0, DURATION + 1e-9, 0.005)
    w = np.clip(np.minimum(t, DURATION - t), 0.0, 1.0)
    win, dwin = 3 * w**2 - 2 * w**3, (6 * w - 6 * w**2) * np.where(t < DURATION / 2, 1.0, -1.0)
    ddwin = (6 - 12 * w) * ((t > 0) & (t < 1) | (t > DURATION - 1) & (t < DURATION))
    omega = 2 * np.pi * 0.3 * (1 + 0.21 * np.arange(robot.dof))
    s, c = np.sin(np.outer(t, omega)), np.cos(np.outer(t, omega))
    lim = robot.limit_arrays()
    centre = np.clip(0.0, lim["lower"] + 0.25, lim["upper"] - 0.25)
    q = centre + 0.2 * win[:, None] * s
    dq = 0.2 * (dwin[:, None] * s + win[:, None] * omega * c)
    ddq = 0.2 * (ddwin[:, None] * s + 2 * dwin[:, None] * omega * c - win[:, None] * omega**2 * s)
    return Trajectory(t, q, dq, ddq, robot.joints, "bench")


def _rehearse(robot, traj, path, rate: float, bitrate: int):
    """(summary, bus seconds per CPU second) of one rehearsal."""
    drives = drives_for(robot, sync_period_ms=1000.0 / rate, bus={"bitrate": bitrate})
    settings = SimSettings(rate=rate)
    cpu = time.process_time()
    summary = record_drives(robot, traj, drives, path, rehearse=RehearsalOptions(settings, start="trajectory"))
    cpu = time.process_time() - cpu
    assert summary.completed, summary.stop
    return summary, summary.bus_time / cpu


def _sim(robot, traj, path) -> tuple[float, float]:
    """(wall, CPU) real-time factors of `sysid record` on the same plant."""
    cpu = time.process_time()
    summary = record_sim(robot, traj, path, SimSettings(rate=100.0))
    return summary.realtime_factor, summary.duration / (time.process_time() - cpu)


@pytest.mark.benchmark
def test_bench_rehearsal_12_drives(tmp_path):
    robot = load_robot("ever6", joints=[f"{side}_joint{i}" for side in "rl" for i in range(1, 7)])
    traj = _twelve_joint_trajectory(robot)
    sim_wall, sim_cpu = max(_sim(robot, traj, tmp_path / "sim.mcap") for _ in range(2))
    runs = [_rehearse(robot, traj, tmp_path / f"r{k}.mcap", 100.0, 1_000_000) for k in range(2)]
    best, best_cpu = max(runs, key=lambda r: r[1])
    # 1 kHz: 12 drives need ~6 Mbit/s at 80 % load with this mapping (a 1 Mbit/s bus carries one): the CPU
    # figure only
    fast, fast_cpu = _rehearse(robot, traj, tmp_path / "k.mcap", 1000.0, 8_000_000)
    result = {
        "benchmark": "rehearsal_12_drives",
        "load_average_1min": os.getloadavg()[0],
        "trajectory_s": DURATION,
        "rate_100hz": {"bus_s": best.bus_time, "wall_s": best.wall_time, "realtime_factor_wall": best.realtime_factor,
                       "realtime_factor_cpu": best_cpu, "frames": best.frames,
                       "sim_record_realtime_factor_wall": sim_wall, "sim_record_realtime_factor_cpu": sim_cpu,
                       "fraction_of_sim_record_cpu": best_cpu / sim_cpu},
        "rate_1khz": {"bus_s": fast.bus_time, "wall_s": fast.wall_time, "realtime_factor_wall": fast.realtime_factor,
                      "realtime_factor_cpu": fast_cpu, "frames": fast.frames, "bitrate": 8_000_000},
    }
    print(json.dumps(result))
    assert best_cpu >= 1.0, result  # the bar: at least real time at 100 Hz (on a core of its own)
