"""The optimiser's clearance constraint: exact Jacobian, and a small problem it makes collision-free."""

from __future__ import annotations

import numpy as np
import pytest

from sysid.collision import check_clearance, collision_geometry, parse_shape
from sysid.collision.gradient import ClearanceModel
from sysid.excitation import Timing, build_trajectory, optimize_series, random_series
from sysid.excitation.clearance_constraint import ClearanceConstraint
from sysid.excitation.optimize import OptimizationOptions
from sysid.excitation.presets import shrink_to_limits
from sysid.model import load_robot
from sysid.regressor import Regressor, base_parameters

# A shelf 0.28 m above the torso frame in front of the right arm: the paper-range motion passes
# under it; an excitation pushing joint 1 (shoulder pitch) and 4 (elbow) to their ranges hits it
# (the SLSQP optimiser of issue 16 reaches 4 mm under a shelf at 0.30 m and 16 mm into one at 0.28 m).
SHELF = {"name": "shelf", "box": {"size": [0.3, 0.6, 0.02], "center": [0.45, -0.2, 0.28]}}


@pytest.fixture(scope="module")
def small():
    robot = load_robot("ever6", joints=["r_joint1", "r_joint4"])
    geometry = collision_geometry(robot, [parse_shape(SHELF, "test")])
    timing = Timing(1.57, 2, None, 50.0)
    regressor = Regressor(robot)
    initial = shrink_to_limits(robot, random_series(robot, 3, 1.57, seed=3, fraction=0.3), timing, regressor)[0]
    return robot, geometry, timing, regressor, base_parameters(regressor), initial


def test_constraint_jacobian_matches_finite_differences(small):
    import casadi as ca

    from sysid.excitation.clearance_constraint import clearance_callback
    from sysid.excitation.window import trajectory_basis

    robot, geometry, timing, *_, initial = small
    t = np.linspace(0.0, timing.duration, 15)
    bq = trajectory_basis(timing, initial.n_harmonics, t)[0]
    constraint = ClearanceConstraint(ClearanceModel(geometry), 0.03)
    fn = clearance_callback(ca, robot, constraint, bq)
    x = ca.MX.sym("x", initial.vector().size)
    jac = ca.Function("j", [x], [ca.jacobian(fn(x), x)])
    x0 = initial.vector().reshape(-1)
    analytic = np.array(jac(x0))
    eps = 1e-6
    numeric = np.column_stack([(np.array(fn(x0 + eps * e)) - np.array(fn(x0 - eps * e))).ravel() / (2 * eps)
                               for e in np.eye(x0.size)])
    # central differences of a smooth soft-min of capsule/box distances: truncation O(eps^2),
    # round-off ~1e-16/eps ~ 1e-10; 1e-6 m/rad leaves room for GJK's 1e-8-ish tolerance on boxes
    assert np.max(np.abs(analytic - numeric)) < 1e-6


def test_small_optimisation_collides_unconstrained_and_not_constrained(small):
    robot, geometry, timing, regressor, base, initial = small
    options = OptimizationOptions(time_limit_s=1e4, samples_per_harmonic=8, max_iter=20, starts=1)
    model = ClearanceModel(geometry)
    start = check_clearance(geometry, *_samples(initial, timing, robot), model=model)
    assert start.ok, start.lines()[:1]  # the start is collision-free: any collision below is the optimiser's
    free, _ = optimize_series(robot, timing, initial, regressor, base, options)
    kept, report = optimize_series(robot, timing, initial, regressor, base, options,
                                   clearance=ClearanceConstraint(model, 0.03))
    hit = check_clearance(geometry, *_samples(free, timing, robot), model=model)
    safe = check_clearance(geometry, *_samples(kept, timing, robot), model=model)
    print(f"unconstrained: {hit.closest} {hit.min_clearance:.4f} m; constrained: {safe.closest} "
          f"{safe.min_clearance:.4f} m, cond {report.final.condition_number:.3f}")
    assert not hit.ok and hit.violations[0].pair.endswith("shelf")
    assert safe.ok and not report.kept_initial
    # on the grid the margin is 3 cm; between grid points (h = 0.17 s) it may dip, but not to contact
    assert safe.min_clearance > 0.0


def _samples(series, timing, robot):
    tr = build_trajectory(series, timing, robot.joints)
    return tr.t, tr.q, tr.dq, tr.ddq
