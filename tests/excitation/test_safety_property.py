"""Property: every exported trajectory starts and ends at rest and respects the limits.

Checked independently of :func:`sysid.excitation.check_limits`: the test reads the written CSV
back and compares it with the robot's limits and with the nominal inverse dynamics itself.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from sysid.errors import LimitViolationError
from sysid.excitation import FourierSeries, Timing, build_trajectory, check_limits, design_excitation
from sysid.excitation import write_excitation
from sysid.model.trajectory_csv import read_trajectory
from sysid.excitation.design import ExcitationResult
from sysid.excitation.criteria import ExcitationQuality
from sysid.model import load_robot, robot_from_urdf
from sysid.regressor import Regressor

from tests.helpers import random_chain_urdf

ROBOTS = {
    "ever6": load_robot("ever6"),
    "vsa_torso": load_robot("vsa_torso"),
    "random4": robot_from_urdf(random_chain_urdf(4, seed=21)),
}
REST_ATOL = 1e-12  # the first and last samples are exact polynomial/series values: round-off only


def _assert_safe_file(robot, path):
    traj = read_trajectory(path)
    assert traj.joints == robot.joints
    for k in (0, -1):
        np.testing.assert_allclose(traj.dq[k], 0.0, rtol=0, atol=REST_ATOL)
        np.testing.assert_allclose(traj.ddq[k], 0.0, rtol=0, atol=REST_ATOL)
    np.testing.assert_allclose(traj.q[0], traj.q[-1], rtol=0, atol=REST_ATOL)  # back where it started
    lim = robot.limit_arrays()
    slack = 1e-9  # the checker's relative round-off allowance
    assert np.all(traj.q >= lim["lower"] - slack) and np.all(traj.q <= lim["upper"] + slack)
    assert np.all(np.abs(traj.dq) <= lim["velocity"] * (1 + slack))
    assert np.all(np.abs(traj.ddq) <= lim["acceleration"] * (1 + slack))
    reg = Regressor(robot)
    tau = reg.torque(traj.q, traj.dq, traj.ddq, reg.nominal())
    assert np.all(np.abs(tau) <= lim["torque"] * (1 + slack))


@settings(max_examples=20, deadline=None, derandomize=True)
@given(name=st.sampled_from(sorted(ROBOTS)), seed=st.integers(0, 2**31 - 1),
       harmonics=st.integers(1, 6), periods=st.integers(1, 2))
def test_random_preset_exports_are_safe(tmp_path_factory, name, seed, harmonics, periods):
    robot = ROBOTS[name]
    result = design_excitation(robot, "random", seed=seed, harmonics=harmonics, periods=periods, rate=50)
    assert result.limits.ok
    path = tmp_path_factory.mktemp("random") / "traj.csv"
    write_excitation(result, path)
    _assert_safe_file(robot, path)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**31 - 1), amplitude=st.floats(0.01, 3.0), omega_f=st.floats(0.5, 3.0))
def test_any_coefficients_are_written_only_when_safe(tmp_path_factory, seed, amplitude, omega_f):
    """Seeded random coefficients, many beyond the limits: a file exists only if it is safe."""
    robot = ROBOTS["ever6"]
    rng = np.random.default_rng(seed)
    n, n_h = robot.dof, 3
    lim = robot.limit_arrays()
    q0 = rng.uniform(lim["lower"] + 0.2, lim["upper"] - 0.2)
    series = FourierSeries(omega_f, amplitude * rng.standard_normal((n, n_h)),
                           amplitude * rng.standard_normal((n, n_h)), q0)
    timing = Timing(omega_f, 1, rate=50)
    traj = build_trajectory(series, timing, robot.joints)
    report = check_limits(robot, traj)
    result = ExcitationResult(robot.name, robot.source, "random", seed, series, timing, traj, report,
                              ExcitationQuality(1.0, 0.0, 1, 1))
    folder = tmp_path_factory.mktemp("any")
    path = folder / "traj.csv"
    try:
        write_excitation(result, path)
    except LimitViolationError as exc:
        assert not report.ok and len(exc.violations) == len(report.violations)
        assert list(folder.iterdir()) == []  # refused: nothing written
        return
    assert report.ok
    _assert_safe_file(robot, path)


def test_property_examples_cover_both_outcomes():
    """The amplitude range of the property above really produces safe and unsafe cases."""
    robot = ROBOTS["ever6"]
    outcomes = set()
    for amplitude in (0.02, 3.0):
        rng = np.random.default_rng(0)
        series = FourierSeries(1.0, amplitude * rng.standard_normal((6, 3)), amplitude * rng.standard_normal((6, 3)),
                               np.full(6, 0.5))
        traj = build_trajectory(series, Timing(1.0, 1, rate=50), robot.joints)
        outcomes.add(check_limits(robot, traj).ok)
    assert outcomes == {True, False}
