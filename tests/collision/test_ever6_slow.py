"""Issue 17's headline: all 12 joints of ever6, optimised without and with the clearance constraint."""

from __future__ import annotations

import pytest

from sysid.excitation import design_excitation
from sysid.model import load_robot, parse_joint_list

# Iteration limits, not wall time, decide both results (deterministic on any machine load).
MAX_ITER = 80


@pytest.mark.slow
def test_twelve_joint_optimum_collides_unless_constrained_and_stays_as_informative():
    robot = load_robot("ever6", joints=parse_joint_list("all"))
    free = design_excitation(robot, "optimized", time_limit_s=1e5, clearance=None, max_iter=MAX_ITER)
    kept = design_excitation(robot, "optimized", time_limit_s=1e5, clearance=0.03, max_iter=MAX_ITER)
    hit, safe = free.clearance, kept.clearance
    worst = hit.violations[0] if hit.violations else None
    print(f"unconstrained: cond {free.quality.condition_number:.3f}, "
          f"{worst.pair if worst else '-'} depth {-1000 * hit.min_clearance:.1f} mm at t={hit.closest[1]:.2f} s; "
          f"constrained: cond {kept.quality.condition_number:.3f}, min clearance {1000 * safe.min_clearance:.1f} mm "
          f"({safe.closest[0]})")
    assert not hit.ok and hit.min_clearance < 0  # the unconstrained optimum drives a hand into the body
    assert safe.ok and safe.min_clearance > 0.0
    assert not kept.optimization.kept_initial
    # the constrained optimum is as informative: condition number within 20 % of the unconstrained one
    assert kept.quality.condition_number <= 1.2 * free.quality.condition_number
