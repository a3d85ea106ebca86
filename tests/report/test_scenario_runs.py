"""Scenario runs from memory and from files: the admittance CSV round trip, keys, the chatter check."""

from __future__ import annotations

import numpy as np
import pytest

from sysid.dataset import write_dataset
from sysid.errors import DatasetError, InputError
from sysid.report import (CHATTER_LIMIT_DEG_S, admittance_csv_path, chatter, load_scenario_run, scenario_key,
                          scenario_run_from_result, write_admittance_csv)
from sysid.runtime.loop import InteractionLog
from sysid.scenarios import ScenarioResult, ScenarioSpec, scenario_dataset


def _result(k: int = 200, alternate: float = 0.0) -> ScenarioResult:
    """A synthetic alpha run: joint r_joint4 (column 5 of 6) swings at 0.5 Hz, plus a ±alternate rad/s
    sample-to-sample velocity oscillation."""
    rng = np.random.default_rng(3)
    t = 0.01 * np.arange(k) + 0.01
    n = 6
    q = np.zeros((k, n))
    dq = np.zeros((k, n))
    q[:, 5] = 1.0 + 0.5 * np.sin(np.pi * t)
    dq[:, 5] = 0.5 * np.pi * np.cos(np.pi * t) + alternate * (-1.0) ** np.arange(k)
    log = InteractionLog(t=t, q=q, dq=dq, current=rng.normal(size=(k, n)), tau_motor=rng.normal(size=(k, n)),
                         tau_ext_true=rng.normal(size=(k, n)), tau_ext_est=rng.normal(size=(k, n)),
                         q_cmd=q + 0.01, dq_cmd=dq, theta_d=q[:, 5:6] - 0.1, alpha=np.linspace(1, 30, k)[:, None],
                         damping=np.full((k, 1), 2.0), admitted=(5,))
    joints = ("l_joint1", "l_joint2", "l_joint4", "r_joint1", "r_joint2", "r_joint4")
    return ScenarioResult(ScenarioSpec(name="alpha", model="nominal", alpha=False), {"overshoot_upper_deg": 1.5},
                          log, joints)


def test_keys_name_what_the_paper_compares():
    assert scenario_key({"name": "alpha", "alpha": True}) == "alpha_on"
    assert scenario_key({"name": "alpha", "alpha": False}) == "alpha_off"
    assert scenario_key({"name": "handshake", "reference": "fixed"}) == "handshake_fixed"
    assert scenario_key({"name": "hug", "target_width": 0.3}) == "hug_0.3"
    with pytest.raises(InputError):
        scenario_key({"name": "dance"})


def test_files_give_back_the_run_in_memory(tmp_path):
    result = _result()
    path = tmp_path / "run.mcap"
    write_dataset(scenario_dataset(result), path)
    write_admittance_csv(result, admittance_csv_path(path))
    memory, files = scenario_run_from_result(result), load_scenario_run(path)
    assert files.key == memory.key == "alpha_off" and files.admitted == ("r_joint4",)
    for name in ("q", "dq", "q_cmd", "tau_ext_est", "tau_ext_true", "t"):
        # MCAP stores float64 (t at 1 ns resolution); the CSV 12 significant digits
        np.testing.assert_allclose(getattr(files, name), getattr(memory, name), rtol=0, atol=1e-9)
    for name in ("theta_d", "alpha", "damping"):
        np.testing.assert_allclose(getattr(files, name), getattr(memory, name), rtol=1e-11, atol=1e-12)
    assert files.metrics["overshoot_upper_deg"] == 1.5


def test_without_the_csv_the_admittance_signals_are_absent_and_a_foreign_csv_is_refused(tmp_path):
    result = _result()
    path = tmp_path / "run.mcap"
    write_dataset(scenario_dataset(result), path)
    assert load_scenario_run(path).theta_d is None
    write_admittance_csv(_result(k=150), admittance_csv_path(path))
    with pytest.raises(DatasetError, match="belongs to another run"):
        load_scenario_run(path)


def test_a_recording_is_not_a_scenario_log(tmp_path):
    result = _result()
    ds = scenario_dataset(result)
    path = tmp_path / "rec.mcap"
    write_dataset(ds.with_metadata(source="sim"), path)
    with pytest.raises(DatasetError, match="not a scenario log"):
        load_scenario_run(path)


def test_chatter_flags_a_velocity_alternating_at_the_loop_rate():
    smooth = chatter(scenario_run_from_result(_result()))["r_joint4"][0]
    # a 0.5 Hz swing of 1.6 rad/s sampled at 100 Hz: second difference ~ (π·0.01)²/2 · 1.6 rad/s ≈ 0.005 deg/s
    assert smooth < 0.05
    shaky = chatter(scenario_run_from_result(_result(alternate=0.2)))["r_joint4"][0]
    # ±0.2 rad/s alternating: θ̇_k − (θ̇_{k−1} + θ̇_{k+1})/2 = ±0.4 rad/s ≈ 22.9 deg/s
    assert shaky == pytest.approx(np.degrees(0.4), rel=0.01) and shaky > CHATTER_LIMIT_DEG_S
