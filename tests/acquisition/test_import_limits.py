"""A log's current or torque against the robot's limits (sysid/acquisition/import_limits.py)."""

from __future__ import annotations

import numpy as np
import pytest

from sysid.acquisition.import_limits import LIMIT_FACTOR, check_against_limits
from sysid.dataset import Dataset
from sysid.errors import UnitError


def _log(robot, scale: float, measured: str, unit: str | None) -> Dataset:
    n, k = 50, robot.dof
    t = np.arange(n) * 0.01
    limit = np.array([m.current_limit for m in robot.motors])
    current = scale * limit * np.sin(np.arange(n))[:, None] * np.ones(k)
    tau = current * robot.torque_per_amp()
    columns = {j: {"current": f"{j}_cur"} for j in robot.joints}
    meta = {"measured": measured, "import": {"columns": columns, "current_unit": unit}}
    return Dataset(t=t, q=np.zeros((n, k)), dq=np.zeros((n, k)), current=current, tau=tau, names=robot.joints,
                   metadata=meta)


def test_current_far_beyond_the_limit_is_a_unit_mistake(ever6) -> None:
    check_against_limits(_log(ever6, 3.0, "current", "A"), ever6, "log.csv")  # peaks at 3x: a motor's peak current
    with pytest.raises(UnitError, match=r"log.csv: column 'l_joint1_cur' reaches .* A, 1e\+03x l_joint1's current "
                                        r"limit 8.18 A .*pass --current-unit mA"):
        check_against_limits(_log(ever6, 1000.0, "current", None), ever6, "log.csv")
    with pytest.raises(UnitError, match="check --current-unit"):  # beyond the factor, not a 1000x mistake
        check_against_limits(_log(ever6, 2 * LIMIT_FACTOR, "current", "A"), ever6, "log.csv")


def test_torque_far_beyond_the_joint_limit_is_a_unit_mistake(ever6) -> None:
    limits = np.array([lim.torque for lim in ever6.limits])  # 30.2 and 14.6 N·m (from the motors file)
    log = _log(ever6, 1.0, "torque", "Nm")
    tau = 1000.0 * limits * np.sin(np.arange(log.n_samples))[:, None]  # N·mm read as N·m
    log = Dataset(t=log.t, q=log.q, dq=log.dq, current=log.current, tau=tau, names=log.names,
                  metadata={"measured": "torque", "import": {"effort_unit": "Nm"}})
    with pytest.raises(UnitError, match="N·mm read as N·m"):
        check_against_limits(log, ever6, "bag")
