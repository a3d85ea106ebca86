"""Clearance along trajectories: distances, their gradient and rate bound, tunnelling between samples."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings, strategies as st

from sysid.collision import check_clearance, collision_geometry, parse_shape
from sysid.collision.gradient import ClearanceModel, soft_min
from sysid.model import load_robot, parse_joint_list


@pytest.fixture(scope="module")
def ever6():
    geometry = collision_geometry(load_robot("ever6", joints=parse_joint_list("all")))
    return geometry, ClearanceModel(geometry)


@settings(max_examples=15, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**31 - 1))
def test_gradient_matches_finite_differences_and_respects_the_rate_bound(ever6, seed):
    geometry, model = ever6
    full = geometry.robot.full_model
    rng = np.random.default_rng(seed)
    q = full.lowerPositionLimit + (full.upperPositionLimit - full.lowerPositionLimit) * rng.random(full.nq)
    d, grad = model.gradients(q)
    eps = 1e-4
    fd = np.column_stack([(model.distances(q + eps * e) - model.distances(q - eps * e)) / (2 * eps)
                          for e in np.eye(full.nv)])
    # separated pairs (the closest points are unique there; in penetration EPA's normal may jump).
    # Central differences: O(eps^2) truncation (~1e-7 m/rad here) plus the distances' own noise over
    # 2 eps. coal's GJK on the chest box stops at 1e-9 m (geometry.create_data) and was seen to jump
    # 6e-11 m between neighbouring poses (seed 1866: 3e-5 m/rad of pure noise at eps = 1e-6), so eps is
    # 1e-4 (noise <= 1e-5 m/rad; measured worst 4.1e-6 over 151 seeds) and 2e-5 m/rad still separates a
    # wrong gradient (O(0.1) m/rad) from noise
    apart = d > 1e-3
    assert np.max(np.abs(fd - grad)[apart], initial=0.0) < 2e-5
    assert np.all(np.abs(grad) <= model.rate_bound + 1e-12)


def test_soft_min_is_a_lower_bound_within_log_p_over_beta():
    d = np.array([0.05, 0.06, 0.2, 0.051])
    s, w = soft_min(d, 300.0)
    assert d.min() - np.log(d.size) / 300.0 <= s <= d.min() and w.sum() == pytest.approx(1.0)


def test_tunnelling_between_samples_is_caught():
    # a 1 cm horizontal plate in front of the right arm at the torso frame's height; joint 1
    # sweeps the straight arm from -30 to 80 deg in 0.25 s, sampled at 16 Hz: the hand passes
    # through the plate between two samples
    robot = load_robot("ever6", joints=["r_joint1"])
    plate = parse_shape({"name": "plate", "box": {"size": [0.4, 0.4, 0.01], "center": [0.45, -0.215, 0.0]}}, "t")
    geometry = collision_geometry(robot, [plate])
    t = np.linspace(0.0, 0.25, 5)
    s = t / t[-1]
    lo, hi = np.radians(-30.0), np.radians(80.0)
    q = (lo + (hi - lo) * (10 * s**3 - 15 * s**4 + 6 * s**5))[:, None]
    dq = ((hi - lo) * (30 * s**2 - 60 * s**3 + 30 * s**4) / t[-1])[:, None]
    ddq = ((hi - lo) * (60 * s - 180 * s**2 + 120 * s**3) / t[-1] ** 2)[:, None]
    report = check_clearance(geometry, t, q, dq, ddq)
    on_samples = report.distances[:, report.pairs.index("r_link6/link6 | plate")]
    assert np.all(on_samples > 0.0)  # no sample sees the contact...
    assert not report.ok and all(v.n_samples == 0 for v in report.violations)  # the refinement does
    assert "between samples" in report.violations[0].line()
    # the same motion sampled at 1 kHz sees the penetration on the samples themselves
    t2 = np.linspace(0.0, 0.25, 251)
    s2 = t2 / t2[-1]
    q2 = (lo + (hi - lo) * (10 * s2**3 - 15 * s2**4 + 6 * s2**5))[:, None]
    dense = check_clearance(geometry, t2, q2)
    assert dense.violations and dense.violations[0].n_samples > 0


def test_violation_reports_time_pair_and_depth(ever6):
    geometry, model = ever6
    robot = geometry.robot
    # right elbow flexed 110 deg with the upper arm rotated 90 deg inward: the forearm enters the chest
    q = np.zeros((3, robot.dof))
    q[1, robot.joints.index("r_joint3")] = np.radians(-90.0)
    q[1, robot.joints.index("r_joint4")] = np.radians(110.0)
    report = check_clearance(geometry, np.array([0.0, 1.0, 2.0]), q, np.zeros_like(q), np.zeros_like(q),
                             model=model)
    v = report.violations[0]
    assert not report.ok and v.time == 1.0 and v.distance < 0 and "torso/chest" in v.pair
    assert "penetration" in v.line() and "t=1.000 s" in v.line()
    assert report.to_dict()["min_clearance_pair"] == report.closest[0]


def _chest_dips(robot, n_samples: int) -> tuple[np.ndarray, np.ndarray]:
    """A smooth motion whose right forearm enters the chest twice (two runs of touching samples)."""
    t = np.linspace(0.0, 4.0, n_samples)
    q = np.zeros((t.size, robot.dof))
    dip = np.clip(np.sin(np.pi * t / 2.0) ** 2, 0.0, 1.0)  # 0 -> 1 -> 0 -> 1 -> 0
    q[:, robot.joints.index("r_joint3")] = np.radians(-90.0) * dip
    q[:, robot.joints.index("r_joint4")] = np.radians(110.0) * dip
    return t, q


@pytest.mark.parametrize("block", [2, 7])  # every sample a block edge; edges inside runs
def test_blocked_refusal_finds_the_whole_checks_contacts(ever6, block):
    from sysid.collision.refusal import refuse_collisions
    from sysid.errors import LimitViolationError

    geometry, model = ever6
    robot = geometry.robot
    t, q = _chest_dips(robot, 41)
    whole = check_clearance(geometry, t, q, model=model)
    expected = [v.line() for v in whole.violations if v.distance < 0]
    assert len({v.time for v in whole.violations if v.n_samples > 1}) >= 2  # runs longer than one sample
    with pytest.raises(LimitViolationError) as refused:
        refuse_collisions(robot, t, q, None, None, "the dips", "move the arm away", block=block)
    # a run crossing a block edge is one violation, with the whole check's worst sample and length
    assert list(refused.value.violations) == expected
