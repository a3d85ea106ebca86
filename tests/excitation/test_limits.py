"""Limit checks and refusal (sysid.excitation.limits, sysid.excitation.io)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from sysid.errors import LimitViolationError, SysidError
from sysid.excitation import check_limits, design_excitation, nominal_torque, write_excitation
from sysid.model import load_robot
from sysid.model.trajectory import Trajectory
from sysid.regressor import Regressor


@pytest.fixture(scope="module")
def slow_ever6(tmp_path_factory):
    """ever6 whose motors file caps every joint at 0.5 rad/s (the paper preset peaks at ~1.06)."""
    path = tmp_path_factory.mktemp("motors") / "slow.yaml"
    path.write_text("defaults: {gear_ratio: 100, torque_constant: 0.0369, current_limit: 8.18,"
                    " limits: {velocity: 0.5, acceleration: 15.0}}\n")
    return load_robot("ever6", motors=path)


def test_torque_is_the_nominal_inverse_dynamics_with_friction(ever6):
    result = design_excitation(ever6, "paper", periods=1, rate=50)
    reg = Regressor(ever6)
    traj = result.trajectory
    expected = reg.torque(traj.q, traj.dq, traj.ddq, reg.nominal())
    np.testing.assert_array_equal(nominal_torque(ever6, traj), expected)  # the same computation
    assert result.limits.peaks["l_joint1"]["tau"] == pytest.approx(np.abs(expected[:, 0]).max())


def test_violations_are_one_line_each_and_refused(slow_ever6, tmp_path):
    result = design_excitation(slow_ever6, "paper", periods=2, rate=100)
    report = result.limits
    assert not report.ok
    assert {v.quantity for v in report.violations} == {"velocity"}
    assert {v.joint for v in report.violations} == set(slow_ever6.joints)
    for v in report.violations:
        assert abs(v.value) > 0.5 and v.limit == math.copysign(0.5, v.value)  # beyond the cap, on its side
        line = v.line()
        assert "\n" not in line and v.joint in line and f"t={v.time:.3f} s" in line and "limit ±0.5 rad/s" in line
    # one violation per run of samples: far fewer lines than offending samples
    assert sum(v.n_samples for v in report.violations) > 3 * len(report.violations)
    out = tmp_path / "traj.csv"
    with pytest.raises(LimitViolationError) as info:
        write_excitation(result, out)
    message = str(info.value)
    assert isinstance(info.value, SysidError) and "nothing written" in message and "--force" in message
    assert "\n" not in message and report.violations[0].line() in message  # one line naming the first
    assert info.value.violations == tuple(report.lines())  # and one line per violation for the CLI
    assert list(tmp_path.iterdir()) == []  # nothing written, no temporary left behind
    write_excitation(result, out, force=True)
    meta = json.loads(out.with_suffix(".json").read_text())
    assert meta["forced"] is True and meta["limits_ok"] is False and meta["limits_check"]["violations"]


def test_position_and_torque_violations_are_found(ever6):
    n = ever6.dof
    t = np.linspace(0, 1, 101)
    lim = ever6.limit_arrays()
    q = np.tile(0.5 * (lim["lower"] + lim["upper"]), (t.size, 1))
    q[40:45, 0] = lim["upper"][0] + 0.1  # above the upper limit for 5 samples
    q[70, 1] = lim["lower"][1] - 0.2  # below the lower limit once
    ddq = np.zeros((t.size, n))
    ddq[10:12, 2] = 0.9 * lim["acceleration"][2]  # within the acceleration limit
    traj = Trajectory(t, q, np.zeros((t.size, n)), ddq, ever6.joints)
    report = check_limits(ever6, traj)
    pos = [v for v in report.violations if v.quantity == "position"]
    assert [(v.joint, v.n_samples) for v in pos] == [("l_joint1", 5), ("l_joint2", 1)]
    assert pos[0].limit == pytest.approx(lim["upper"][0]) and pos[1].limit == pytest.approx(lim["lower"][1])
    assert pos[1].time == pytest.approx(0.7)
    assert not [v for v in report.violations if v.quantity == "acceleration"]
    assert "upper limit" in pos[0].line() and "lower limit" in pos[1].line()


def test_torque_violation(ever6, tmp_path):
    """A motors file with a 2 N·m cap: holding the arms against gravity alone exceeds it."""
    path = tmp_path / "weak.yaml"
    path.write_text("defaults: {gear_ratio: 100, torque_constant: 0.0369, limits: {torque: 2.0, acceleration: 15}}\n")
    weak = load_robot("ever6", motors=path)
    report = design_excitation(weak, "paper", periods=1, rate=50).limits
    torque = [v for v in report.violations if v.quantity == "torque"]
    assert torque and all(abs(v.value) > 2.0 and abs(v.limit) == 2.0 for v in torque)
    assert report.usage()[torque[0].joint]["torque"] > 1.0
