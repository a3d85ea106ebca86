"""Real logs: the Kinova Gen3 files import with the documented mapping, at one rate, stale rows counted.

The data live beside the repository (``<repo>/../shared/real/kinova_gen3``, or ``$SYSID_REAL_DIR``);
the tests skip when they are absent.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from sysid.acquisition.import_mapping import log_mapping
from sysid.acquisition.importer import import_log
from sysid.model import load_robot

ROOT = Path(__file__).resolve().parents[2]
REAL = Path(os.environ.get("SYSID_REAL_DIR", ROOT.parent / "shared" / "real"))
KINOVA = REAL / "kinova_gen3"
DATA = ROOT / "tests" / "data"

pytestmark = pytest.mark.skipif(not (KINOVA / "gen3_7dof.urdf").is_file(),
                                reason=f"real Kinova Gen3 logs not found in {KINOVA} (set SYSID_REAL_DIR)")


@pytest.fixture(scope="module")
def gen3():
    return load_robot(KINOVA / "gen3_7dof.urdf", motors=DATA / "kinova_gen3_motors.yaml")


@pytest.mark.parametrize("name", ["RecordTrajectory_quadratic", "opti_traj_testing1"])
def test_current_logs_import_on_one_1khz_grid(gen3, name: str) -> None:
    res = import_log(KINOVA / f"{name}.csv.gz", gen3, mapping=log_mapping({}, DATA / "kinova_gen3_current.yaml"))
    ds, cleaning = res.dataset, res.dataset.metadata["import"]["cleaning"]
    assert ds.names == gen3.joints and ds.metadata["rate_hz"] == 1000.0  # identification and validation alike
    assert ds.metadata["measured"] == "current"
    n_rows = cleaning["rows_read"]
    assert ds.n_samples == n_rows  # a sample index: every row is on the grid, nothing trimmed
    assert cleaning["stale_rows_dropped"] + cleaning["stale_positions_interpolated"] > 0  # they exist in these logs
    assert "stale rows" in res.summary
    nk = np.array([9.13] * 4 + [5.85] * 3)  # the README's current-to-torque factors
    np.testing.assert_allclose(ds.tau, ds.current * nk, rtol=1e-15)
    # After the stale positions are gone, no two consecutive samples repeat every joint's position
    # while the logged velocity says the arm moves by more than 1e-4 rad in that step.
    same = (np.diff(ds.q, axis=0) == 0).all(axis=1)
    moving = (np.abs(ds.dq[1:]) * 1e-3 > 1e-4).any(axis=1)
    assert not (same & moving).any()


def test_torque_sensor_log_imports(gen3) -> None:
    res = import_log(KINOVA / "RecordTrajectory_quadratic.csv.gz", gen3,
                     mapping=log_mapping({}, DATA / "kinova_gen3_torque.yaml"))
    ds = res.dataset
    assert ds.metadata["measured"] == "torque" and ds.metadata["rate_hz"] == 1000.0
    assert np.abs(ds.tau[:, 1]).max() > 10.0  # joint 2 carries the arm: tens of N·m
