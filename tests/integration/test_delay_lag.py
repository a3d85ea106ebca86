"""Simulated ever6 with a 2 ms first-order current lag: ``sysid fit --delay auto`` finds its delay and,
with it, reaches the true parameters' held-out error on the same processed samples.

What is compared: the simulator's lag ``τ_c dI/dt = I_true − I`` (τ_c = 2 ms, run at the 1 kHz
driver rate, :class:`sysid.acquisition.sensors.SensorModel`) delays slow signals by its 0 Hz group
delay, ``dt/2 + a/(1 − a)`` ticks = 2.0415 ms (``current_lag_delay_s`` in the recording's
metadata, ≈ τ_c); the delay the fit finds must be within 0.5 ms of it. The truth's held-out error
is the true parameters' RMSE against the raw validation torque on the very samples the fit's
validation used (its cut-off and its delay). Numbers for other settings: ``python -m
tests.delay_table sim``.
"""

from __future__ import annotations

import json

import pytest

from tests.delay_table import fit_and_truth, record_lagged

pytestmark = pytest.mark.slow  # two recordings (~6 s) and three fits


@pytest.fixture(scope="module")
def lagged(tmp_path_factory):
    folder = tmp_path_factory.mktemp("lag")
    return folder, *record_lagged(folder, 2.0, 0.0)


def test_auto_delay_recovers_a_2ms_current_lag(lagged, capsys):
    folder, train, val = lagged
    auto = fit_and_truth(train, val, "auto", folder)
    off = fit_and_truth(train, val, "off", folder)
    print(f"delay found {1e3 * auto['delay_s']:.3f} ms, lag's delay {1e3 * auto['lag_delay_s']:.4f} ms; validation "
          f"RMSE auto {auto['rmse']:.4f}, off {off['rmse']:.4f}, truth (auto's samples) {auto['truth_rmse']:.4f} N·m, "
          f"floor {auto['floor']:.4f}")
    assert auto["lag_delay_s"] == pytest.approx(2.0415e-3, abs=1e-7)
    assert abs(auto["delay_s"] - auto["lag_delay_s"]) < 0.5e-3  # the bar (measured: 0.02 ms off)
    assert auto["rmse"] <= 1.1 * auto["truth_rmse"]  # the bar (measured 1.00)
    # the params' own RMSE, recomputed on the samples the truth is scored on: the same samples indeed
    assert auto["fit_rmse_here"] == pytest.approx(auto["rmse"], rel=1e-9)
    assert auto["rmse"] < off["rmse"]  # the delay helps: without it the lag is model error


def test_report_shows_the_delay(lagged):
    from sysid_cli.app import main

    folder, train, val = lagged
    params = folder / f"params_{train.stem}_auto.json"
    if not params.exists():
        fit_and_truth(train, val, "auto", folder)
    run = folder / "run"
    run.mkdir(exist_ok=True)
    (run / "params.json").write_text(params.read_text())
    assert main(["report", str(run), "-o", str(run / "report.html"), "-q"]) == 0
    text = (run / "report.html").read_text(encoding="utf-8")
    delay = json.loads(params.read_text())["fit"]["delay"]
    assert "Delay of the torque chosen by cross-validation" in text
    assert f"{1e3 * delay['delay_s']:.3f}" in text and "delay of the torque behind the kinematics" in text
