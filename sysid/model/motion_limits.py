"""Whether measured motion stayed inside the joint limits: one rule for ``record`` and ``fit``.

A recording is made of a trajectory designed inside the limits (``sysid excite`` checks its
peaks), so measured motion outside them means the run went wrong: an external torque or a
payload the controller could not hold, a controller too slow to track, a diverging simulation.
``sysid record`` refuses such a recording (exit 3, the file kept and named) and ``sysid fit``
flags it (a ``limits:`` warning).

The margins allow for what a good run measures beyond the designed motion: encoder
quantisation and tracking error (0.14° on ever6's paper trajectory) at a position limit, and
differentiation noise at a velocity limit.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from sysid.model.drives import JointLimits

__all__ = ["POSITION_MARGIN_RAD", "VELOCITY_MARGIN", "motion_violations"]

#: How far [rad] a measured position may pass a position limit before the motion is said to leave it (1°).
POSITION_MARGIN_RAD = math.radians(1.0)
#: Fraction by which a measured speed may exceed the velocity limit before it is said to leave it (10 %).
VELOCITY_MARGIN = 0.10


def motion_violations(names: Sequence[str], limits: Sequence[JointLimits], q_min: np.ndarray, q_max: np.ndarray,
                      speed_max: np.ndarray) -> list[str]:
    """One line per joint whose measured motion left its limits (beyond the margins above).

    Args:
        names: n joint names.
        limits: n joint limits.
        q_min, q_max: (n,) lowest and highest measured positions [rad].
        speed_max: (n,) largest measured speed magnitude [rad/s].

    Returns:
        Lines such as ``"r_joint1 reached 7001.0 deg, outside [-30.0, 80.0] deg"``; empty when
        every joint stayed inside (a non-finite value counts as outside).
    """
    out: list[str] = []
    for k, (name, lim) in enumerate(zip(names, limits)):
        lo, hi, v = float(q_min[k]), float(q_max[k]), float(speed_max[k])
        if not (lo >= lim.lower - POSITION_MARGIN_RAD and hi <= lim.upper + POSITION_MARGIN_RAD):
            worst = hi if not (hi <= lim.upper + POSITION_MARGIN_RAD) else lo
            out.append(f"{name} reached {math.degrees(worst):.1f} deg, outside [{math.degrees(lim.lower):.1f}, "
                       f"{math.degrees(lim.upper):.1f}] deg")
        if math.isfinite(lim.velocity) and not (v <= lim.velocity * (1.0 + VELOCITY_MARGIN)):
            out.append(f"{name} reached |q̇| {v:.3g} rad/s, above its limit {lim.velocity:.3g} rad/s")
    return out
