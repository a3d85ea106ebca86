"""Collision geometry and clearance: no trajectory sysid writes, runs or replays may hit itself.

* :mod:`~sysid.collision.shapes` — capsules, spheres, boxes, half-spaces, convex hulls of meshes
  (:class:`Shape`) from YAML;
* :mod:`~sysid.collision.sources` — where a robot's shapes come from: its collision YAML, its
  URDF's ``<collision>`` elements (meshes found through ``--package-dir``, ``ROS_PACKAGE_PATH``,
  installed packages), ``--collision FILE``; what cannot be checked is listed;
* :mod:`~sysid.collision.geometry` — a robot's shapes and the checked pairs (:func:`collision_geometry`);
* :mod:`~sysid.collision.environment` — user shapes (table, box) from ``--environment env.yaml``;
* :mod:`~sysid.collision.clearance` — minimum distance along a trajectory, with a bound that
  catches tunnelling between samples (:func:`check_clearance`);
* :mod:`~sysid.collision.gradient` — distances and their gradients for the optimiser.

pinocchio's GeometryModel and coal compute the distances.
"""

from __future__ import annotations

from sysid.collision.clearance import ClearanceReport, ClearanceViolation, check_clearance, clearance_refusal
from sysid.collision.environment import load_environment
from sysid.collision.geometry import CollisionGeometry, collision_geometry, load_collision_yaml, urdf_collision_shapes
from sysid.collision.gradient import ClearanceModel
from sysid.collision.shapes import KINDS, Shape, parse_shape
from sysid.collision.sources import RobotShapes, robot_shapes

__all__ = ["KINDS", "ClearanceModel", "ClearanceReport", "ClearanceViolation", "CollisionGeometry", "RobotShapes",
           "Shape", "check_clearance", "clearance_refusal", "collision_geometry", "load_collision_yaml",
           "load_environment", "parse_shape", "robot_shapes", "urdf_collision_shapes"]
