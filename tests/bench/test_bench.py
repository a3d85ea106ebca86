"""`sysid bench` runs and reports every key; its parts measure what they claim.

These are not timed tests: the numbers depend on the machine. Sizes are shrunk with
``SYSID_BENCH_SCALE`` (or a library :class:`BenchSizes`) so each run takes seconds.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from sysid.bench import KEYS, SCHEMA, BenchError, BenchSizes, SyntheticLog, run_bench, run_child, sizes_from_env
from sysid.bench.data import iter_synthetic_blocks, synthetic_dataset, write_synthetic_log
from sysid.dataset import read_dataset
from sysid.errors import InputError
from sysid.model import load_robot
from sysid.regressor.regressor import Regressor

TINY = BenchSizes(accumulate_s=1.0, replay_s=1.0, sim_s=2.5, fit_s=2.0, memory_s=4.0, memory_long_s=8.0,
                  record_s=(8.0, 16.0), methods_s=4.0, repeats=1, scale=1e-3)


@pytest.fixture(scope="module")
def ever6_all():
    return load_robot("ever6", joints=[])


def _bench_cli(*args: str, scale: str = "0.03") -> subprocess.CompletedProcess:
    env = {**os.environ, "SYSID_BENCH_SCALE": scale}
    return subprocess.run([sys.executable, "-m", "sysid_cli.app", "bench", *args], capture_output=True, text=True,
                          env=env, timeout=300)


def test_quick_run_prints_every_key_as_text_and_json(tmp_path):
    # one run checks both outputs: the text on stdout and the same report as JSON in -o
    result = _bench_cli("--quick", "--repeats", "1", "-o", str(tmp_path / "bench.json"))
    assert result.returncode == 0, result.stderr
    for key in KEYS:
        assert key in result.stdout
    assert "skipped" in result.stdout
    report = json.loads((tmp_path / "bench.json").read_text())
    assert report["schema"] == SCHEMA and report["quick"] is True
    for key in KEYS:
        assert key in report, key
    skipped = ("fit_1h_peak_rss_mb", "fit_rss_growth_ratio", "record_rss_ratio")  # skipped with --quick
    assert KEYS[-3:] == skipped and all(report[key] is None for key in skipped)
    for key in KEYS[:-3]:
        assert isinstance(report[key], float) and math.isfinite(report[key]) and report[key] > 0, (key, report[key])
    assert report["sizes"]["scale"] == pytest.approx(0.03)
    assert set(report["targets"]) <= set(KEYS)
    assert {"regressor", "replay", "qp", "sim", "fit"} <= set(report["details"])
    # the QP and the reference BVLS solve the same problem to the same point
    assert report["details"]["qp"]["max_scaled_difference"] < 1e-6


def test_bad_scale_is_one_line_error():
    result = _bench_cli("--quick", scale="2")
    assert result.returncode == 2 and "SYSID_BENCH_SCALE" in result.stderr
    assert "Traceback" not in result.stderr and len(result.stderr.strip().splitlines()) == 1


@pytest.mark.slow  # a whole bench run with the 1 h fit's child (the child mechanism: the run_child tests)
def test_full_run_measures_peak_memory_of_a_child(tmp_path):
    report = run_bench(quick=False, sizes=TINY, workdir=tmp_path).to_dict()
    assert report["fit_1h_peak_rss_mb"] > 50.0  # an interpreter with numpy, scipy, pinocchio, casadi
    memory = report["details"]["memory"]
    assert memory["samples"] == 4000 and memory["long"]["samples"] == 8000
    # the ratio is the two children's own figures, whatever they are
    assert report["fit_rss_growth_ratio"] == pytest.approx(memory["long"]["peak_rss_mb"] / memory["peak_rss_mb"])
    assert (tmp_path / "longer.mcap").is_file() and (tmp_path / "long.json").is_file()
    assert not (tmp_path / "long.mcap").exists()  # the shorter log is removed before the longer one is written
    recorded = report["details"]["record_memory"]  # 1 kHz recordings of a short and a longer design
    assert recorded["long"]["design_s"] > recorded["short"]["design_s"] and recorded["short"]["peak_rss_mb"] > 50.0
    assert report["record_rss_ratio"] == pytest.approx(recorded["long"]["peak_rss_mb"] / recorded["short"]["peak_rss_mb"])


def test_run_child_reports_that_childs_peak():
    script = "import numpy as np; a = np.ones(40 * 2**20 // 8 * 5); print(a.sum() > 0)"  # 200 MB touched
    run = run_child([sys.executable, "-c", script])
    assert run.stdout.strip() == "True"
    assert 200.0 < run.peak_rss_mb < 400.0  # 200 MB of array plus the interpreter and numpy


def test_run_child_peak_is_the_childs_own_not_the_callers():
    """Linux keeps a process's pre-exec high-water mark: started directly from a caller holding 300 MB, a
    20 MB child reported at least 300 MB. The launcher makes the figure the child's own."""
    held = np.ones(300 * 2**20 // 8)  # 300 MB touched in this process
    run = run_child([sys.executable, "-c", "import numpy as np; a = np.ones(20 * 2**20 // 8); print(a.sum() > 0)"])
    assert held.sum() > 0 and run.stdout.strip() == "True"
    assert run.peak_rss_mb < 200.0  # 20 MB of array plus the interpreter and numpy (~30 MB), far below 300


def test_run_child_failure_is_bench_error():
    with pytest.raises(BenchError, match="boom"):
        run_child([sys.executable, "-c", "import sys; sys.stderr.write('boom\\n'); sys.exit(3)"])


def test_run_child_kills_a_command_past_its_timeout():
    """The timeout is a timer beside a blocking wait (a polling wait rounded every time up to its
    50 ms sleeps): a command past it is killed, its process group with it, and said as such."""
    import time

    started = time.perf_counter()
    with pytest.raises(BenchError, match="no answer within"):
        run_child([sys.executable, "-c", "import time; time.sleep(30)"], timeout_s=0.5)
    assert time.perf_counter() - started < 10.0  # killed at 0.5 s, not left to sleep its 30 s
    assert run_child([sys.executable, "-c", "import time; time.sleep(0.3)"]).seconds >= 0.3  # waited to its end


def test_sizes_from_env(monkeypatch):
    monkeypatch.setenv("SYSID_BENCH_SCALE", "0.5")
    sizes = sizes_from_env(2)
    assert sizes.fit_s == 30.0 and sizes.memory_s == 1800.0 and sizes.memory_long_s == 7200.0
    assert sizes.repeats == 2 and sizes.scale == 0.5
    monkeypatch.setenv("SYSID_BENCH_SCALE", "x")
    with pytest.raises(InputError, match="SYSID_BENCH_SCALE"):
        sizes_from_env()


def test_synthetic_torque_is_the_nominal_regressor_model(ever6_all):
    """Noise-free synthetic torque equals Y·φ_nominal + known armature torque (to rounding)."""
    log = SyntheticLog(0.2, 1000.0, seed=3, q_noise=0.0, dq_noise=0.0, current_noise=0.0)
    ds = synthetic_dataset(ever6_all, log)
    from sysid.excitation import random_series

    q, dq, ddq = random_series(ever6_all, seed=3).evaluate(ds.t)
    reg = Regressor(ever6_all)
    expected = reg.torque(q, dq, ddq, reg.nominal())
    assert np.allclose(ds.q, q, rtol=0, atol=0)
    # RNEA and the regressor round differently; 1e-9 N·m is far below any torque here (~1-50 N·m)
    assert np.max(np.abs(ds.tau - expected)) < 1e-9


def test_streamed_log_equals_the_blocks(ever6_all, tmp_path):
    log = SyntheticLog(2.5, 1000.0, seed=4, block_s=1.0)
    blocks = list(iter_synthetic_blocks(ever6_all, log))
    assert [b.n_samples for b in blocks] == [1000, 1000, 500]
    back = read_dataset(write_synthetic_log(ever6_all, log, tmp_path / "s.mcap"))
    assert np.array_equal(back.q, np.concatenate([b.q for b in blocks]))
    assert np.array_equal(back.tau, np.concatenate([b.tau for b in blocks]))
    assert back.names == ever6_all.joints


def test_targets_are_judged_at_full_scale_only():
    from sysid.bench import BenchReport, TARGETS

    results = {key: None for key in KEYS}
    results.update(regressor_ratio=1.2, replay_ratio=1.6, replay_realtime_factor_1khz=250.0, fit_60s_seconds=3.0)
    full = BenchReport(results, {}, {}, BenchSizes(), quick=True).targets()
    assert set(full) == set(TARGETS)
    assert full["regressor_ratio"]["met"] is True and full["replay_ratio"]["met"] is False
    assert full["replay_realtime_factor_1khz"]["met"] is True and full["fit_1h_peak_rss_mb"]["met"] is None
    shrunk = BenchReport(results, {}, {}, BenchSizes().scaled(0.1), quick=True).targets()
    assert all(t["met"] is None for t in shrunk.values())
    assert shrunk["regressor_ratio"]["target"] == "<= 1.5"


def test_memory_long_log_must_be_longer():
    with pytest.raises(InputError, match="memory_long_s"):
        BenchSizes(memory_s=3600.0, memory_long_s=3600.0)


@pytest.mark.slow
def test_default_over_explicit_times_unwatched_runs_of_the_same_fit(ever6_all, tmp_path, monkeypatch):
    """The defaults once under the PSS watch (its processes and PSS reported), then ``repeats`` unwatched
    runs of each fit timed: the same samples and parameters in both, and in both runs of the defaults."""
    import sysid.bench.default_cost as cost

    watched: list[list[str]] = []
    real = cost.run_child_sampled

    def counting(argv, **kwargs):
        watched.append(list(argv))
        return real(argv, **kwargs)

    monkeypatch.setattr(cost, "run_child_sampled", counting)
    out = cost.default_over_explicit(ever6_all, 3.0, tmp_path, repeats=2, rate_hz=200.0)
    assert len(watched) == 1 and "--cutoff" not in watched[0]  # the defaults' first run only
    assert len(out["times_s"]["default"]) == len(out["times_s"]["explicit"]) == 2
    assert out["ratio"] == min(out["times_s"]["default"]) / min(out["times_s"]["explicit"]) > 0
    assert out["max_parameter_rel_diff"] <= cost.PARAMETER_RTOL
    assert out["default_peak_processes"] >= 1 and out["default_peak_tree_pss_mb"] > 0
