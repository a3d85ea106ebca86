"""The reach runner: results, figures, both arms, the joint plan, and its errors."""

from __future__ import annotations

import numpy as np
import pytest

from sysid.errors import InputError, JointMismatchError, LimitViolationError, UnreachableTargetError
from sysid.model import load_robot
from sysid.pipeline.reach_run import ReachSpec, run_reach, settling_time


@pytest.fixture(scope="module")
def torso():
    return load_robot("vsa_torso")


def test_settling_time_definition():
    t = np.arange(6) * 0.5
    assert settling_time(t, np.array([5, 3, 0.5, 2, 0.5, 0.2]), 1.0) == 2.0  # last entry into the band
    assert settling_time(t, np.array([5, 3, 0.5, 0.2, 0.5, 2.0]), 1.0) is None  # out of the band at the end
    assert settling_time(t, np.zeros(6), 1.0) == 0.0


@pytest.mark.parametrize("arm, target, plan", [("left", (0.2, 0.54, -0.05), "cartesian"),
                                               ("right", (0.15, 0.16, -0.1), "joint")])
def test_reach_result_shapes_and_figures(torso, arm, target, plan):
    spec = ReachSpec(arm=arm, target=target, tmove_s=1.5, hold_s=1.5, plan=plan)
    res = run_reach(torso, spec)
    n_t = res.plan.n_ticks
    assert res.q.shape == (n_t, 8) and res.tau.shape == (n_t - 1, 8) and res.tool.shape == (n_t, 3)
    assert res.t[-1] == pytest.approx(3.0)
    np.testing.assert_allclose(res.error[-1], res.final_error_m)
    summary = res.summary()
    for key in ("final_error_m", "settling_time_s", "peak_joint_velocity", "saturated"):
        assert key in summary
    assert summary["arm"] == arm and summary["gravity"] == "none" and summary["plan"] == plan
    assert res.final_error_m < 5e-3 and 0.3 < res.peak_joint_velocity < 3.0  # reached, within the 3 rad/s limit
    other = [j for j in torso.joints if not j.startswith(arm[0])]
    idx = [torso.joints.index(j) for j in other]
    assert np.abs(res.q[:, idx] - res.q[0, idx]).max() < np.radians(0.5)  # the other arm holds its pose


def test_reach_errors(torso):
    with pytest.raises(UnreachableTargetError, match="out of reach"):
        run_reach(torso, ReachSpec(arm="right", target=(0.0, 0.16, 0.4)))
    with pytest.raises(LimitViolationError, match=r"use --tmove \d+ or longer"):
        run_reach(torso, ReachSpec(arm="right", target=(0.2, 0.1, -0.05), tmove_s=0.3))
    with pytest.raises(JointMismatchError, match="needs joints"):
        run_reach(load_robot("vsa_torso", joints=["l_joint1", "l_joint2", "l_joint3", "l_joint4"]),
                  ReachSpec(arm="right", target=(0.2, 0.1, -0.05)))
    with pytest.raises(InputError, match="--arm right or --arm left"):
        ReachSpec(arm="both", target=(0.2, 0.1, -0.05))
    with pytest.raises(InputError, match="0.008"):
        ReachSpec(arm="right", target=(0.2, 0.1, -0.05), dt=0.05)
    with pytest.raises(InputError, match="--start"):
        run_reach(torso, ReachSpec(arm="right", target=(0.2, 0.1, -0.05), start_deg={"r_joint1": 90.0}))
