"""`sysid bench --whole-job`: the inputs and the OLS floor are what they claim; the ratio is measured.

The default test checks the floor script on a short log (it must be a real fit, not a stub:
its validation error reaches the log's noise); the benchmark measures the whole job.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from sysid.bench.whole_job import OLS_FLOOR, WHOLE_JOB_SCHEMA, panda_urdf, run_whole_job, write_job_inputs
from sysid.errors import BenchError

try:
    panda_urdf()
except BenchError as exc:
    pytest.skip(str(exc), allow_module_level=True)


def test_ols_floor_fits_the_synthetic_job(tmp_path: Path) -> None:
    files = write_job_inputs(tmp_path, seconds=4.0)
    train = np.loadtxt(files["train"], delimiter=",", skiprows=1)
    assert train.shape == (400, 1 + 3 * 7)  # t and 7 x (q, dq, i) at 100 Hz
    script = tmp_path / "floor.py"
    script.write_text(OLS_FLOOR)
    joints = ",".join(f"panda_joint{k}" for k in range(1, 8))
    subprocess.run([sys.executable, str(script), str(files["urdf"]), str(files["train"]), str(files["val"]),
                    str(tmp_path / "ols.json"), joints], check=True, capture_output=True, timeout=120)
    ols = json.loads((tmp_path / "ols.json").read_text())
    tau_scale = float(np.std(train[:, 15:]))  # torque columns (N*K = 1): N*m
    # The log's current noise is 0.05 N*m; unfiltered q'' from np.gradient adds model error, and
    # 4 s of data leave the OLS under-determined in some directions: well under 10 % of the
    # torque's spread shows it fitted, far above the noise it cannot beat.
    assert 0.04 < ols["train_rmse"] and ols["validation_rmse"] < 0.1 * tau_scale, (ols, tau_scale)


@pytest.mark.benchmark
def test_whole_job_within_twice_the_ols_floor(tmp_path: Path) -> None:
    report = run_whole_job(repeats=3, workdir=tmp_path)
    print(json.dumps({k: v for k, v in report.items() if k != "floor"}, indent=1))
    assert report["schema"] == WHOLE_JOB_SCHEMA
    assert report["accuracy"]["sysid_validation_rmse"] <= report["accuracy"]["ols_validation_rmse"]
    assert report["whole_job_ratio_vs_ols"] <= 2.0, report["whole_job_ratio_vs_ols"]  # issue 16 target
    if report["figaroh_seconds"] is not None:
        # Same OLS on the same regressor: FIGAROH's held-out error equals the floor's.
        assert report["accuracy"]["figaroh_validation_rmse"] == pytest.approx(report["accuracy"]["ols_validation_rmse"],
                                                                              rel=1e-6)
        assert report["whole_job_ratio_vs_figaroh"] <= 0.5, report["whole_job_ratio_vs_figaroh"]  # issue 16 target
