"""Clearance of the paper's interaction scenarios: the arms' motion, and the hug's body as an environment shape.

The hug's body (:class:`sysid.runtime.human.BodyContact`) is an elliptic cylinder, width along
y, depth along x, vertical axis, centred in front of the robot. Here it becomes a coal
ellipsoid with the same horizontal semi-axes and a vertical semi-axis of :data:`BODY_HALF_HEIGHT_M`
(3 m), centred at the height of the torso frame: within ±0.3 m of that height its horizontal
section is the cylinder's to 0.5 % of its size. Contact with it is intended (the arms close
around it) and reported as a contact; the arms against each other, the chest and the head are
checked like any trajectory. Every scenario's measured joint positions are checked at the
10 ms loop rate.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from sysid.collision.clearance import ClearanceReport, check_clearance
from sysid.collision.geometry import collision_geometry
from sysid.collision.shapes import Shape

__all__ = ["BODY_HALF_HEIGHT_M", "body_shape", "scenario_clearance"]

#: Vertical semi-axis of the ellipsoid standing in for the hug's body cylinder [m].
BODY_HALF_HEIGHT_M: float = 3.0


def body_shape(width: float, depth: float, center_x: float, name: str = "body") -> Shape:
    """The hug's body as an environment ellipsoid (semi-axes depth/2, width/2, 3 m) [m]."""
    return Shape(name, "ellipsoid", None, size=np.array([depth / 2.0, width / 2.0, BODY_HALF_HEIGHT_M]),
                 points=np.array([[center_x, 0.0, 0.0]]))


def scenario_clearance(result: Any, environment: Sequence[Shape] = (), intended: Sequence[str] = ()
                       ) -> ClearanceReport | None:
    """The clearance of a :class:`sysid.scenarios.ScenarioResult` (None without its robot).

    Args:
        result: the run (its robot, log and spec).
        environment: shapes the scenario adds (the hug's body, :func:`body_shape`).
        intended: names of the environment shapes the arms are meant to touch.
    """
    robot = getattr(result, "robot", None)
    if robot is None:
        return None
    geometry = collision_geometry(robot, list(environment), intended=list(intended))
    log = result.log
    return check_clearance(geometry, log.t, log.q, log.dq)
