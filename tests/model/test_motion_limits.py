"""Measured motion against the joint limits (sysid/model/motion_limits.py)."""

from __future__ import annotations

import math

import numpy as np

from sysid.model.drives import JointLimits
from sysid.model.motion_limits import POSITION_MARGIN_RAD, VELOCITY_MARGIN, motion_violations


def test_outside_by_more_than_the_margins_is_named() -> None:
    lim = [JointLimits(math.radians(-30), math.radians(80), velocity=4.29, joint="r_joint1")]
    inside = motion_violations(["r_joint1"], lim, np.array([lim[0].lower - 0.9 * POSITION_MARGIN_RAD]),
                               np.array([lim[0].upper]), np.array([4.29 * (1 + 0.9 * VELOCITY_MARGIN)]))
    assert inside == []
    # the probe: --tau-ext step:r_joint1:50:1 took r_joint1 to 7001 deg at 20.8 rad/s
    lines = motion_violations(["r_joint1"], lim, np.array([math.radians(25)]), np.array([math.radians(7001)]),
                              np.array([20.8]))
    assert lines == ["r_joint1 reached 7001.0 deg, outside [-30.0, 80.0] deg",
                     "r_joint1 reached |q̇| 20.8 rad/s, above its limit 4.29 rad/s"]
    assert motion_violations(["r_joint1"], lim, np.array([np.nan]), np.array([0.0]), np.array([0.0]))  # NaN: out
