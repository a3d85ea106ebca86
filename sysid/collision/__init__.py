"""Collision geometry and clearance: no trajectory sysid writes, runs or replays may hit itself.

* :mod:`~sysid.collision.shapes` — capsules, spheres, boxes, half-spaces (:class:`Shape`) from YAML;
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

__all__ = ["KINDS", "ClearanceModel", "ClearanceReport", "ClearanceViolation", "CollisionGeometry", "Shape",
           "check_clearance", "clearance_refusal", "collision_geometry", "load_collision_yaml", "load_environment",
           "parse_shape", "urdf_collision_shapes"]
