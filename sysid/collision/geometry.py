"""A robot's collision geometry: shapes per link, environment shapes, and the pairs that are checked.

Where the shapes come from (:mod:`sysid.collision.sources`): a bundled robot's
``collision.yaml``; any other URDF's ``<collision>`` elements, meshes as their convex hulls
(``package://`` found through ``--package-dir``, ``ROS_PACKAGE_PATH`` or the folders above the
URDF); either replaced or extended per link by ``--collision FILE``; plus environment shapes
(:mod:`sysid.collision.environment`). Elements that cannot be checked are listed in
:attr:`CollisionGeometry.unchecked` and counted by every summary.

Which pairs are checked (the allowed-pairs rule, SRDF-like: adjacent links and links in
contact at a reference pose are disabled, documented in README.md):

1. shapes on the same rigid body (same pinocchio joint: fixed joints merge links) never;
2. links one joint apart (parent and child) never: they meet at their joint by construction;
3. links two joints apart only if their clearance at the reference pose (every joint at 0, or
   at the nearest limit) is at least :data:`NEAR_M` (the default margin, 3 cm): the link between
   them holds such a pair together (an elbow housing makes upper arm and forearm touch at every
   pose, ever6's shoulder housing stays 2.8 cm from its upper arm at every pose);
4. links farther apart that touch or overlap at the reference pose (signed distance <=
   :data:`CONTACT_M`) never: a vendor mesh that overlaps another at rest is a modelling
   artefact, as an SRDF's "Default" disabled pairs are;
5. pairs listed under ``allow:`` never;
6. every other pair of robot links, and every environment shape against every moving link.

Everything is computed on the robot's full model (locked joints at their lock angles), so a
locked joint's links are still where they are.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from sysid.collision.shapes import Shape
from sysid.collision.sources import load_collision_yaml, robot_shapes, urdf_collision_shapes
from sysid.errors import InputError
from sysid.model.robot import RobotSpec
from sysid.model.xml_text import parse_xml
from sysid.paths import read_input_text

__all__ = ["CONTACT_M", "NEAR_M", "CollisionGeometry", "collision_geometry", "load_collision_yaml", "urdf_collision_shapes"]


#: Rule 3's threshold [m]: links two joints apart closer than this at the reference pose are not checked.
NEAR_M: float = 0.03

#: Rule 4's threshold [m]: links farther apart in contact (closer than this) at the reference pose are not checked.
CONTACT_M: float = 0.0


@dataclass(frozen=True, eq=False)
class CollisionGeometry:
    """Shapes on a robot's links and in its environment, with the pinocchio/coal models to query them.

    Attributes:
        robot: the robot (its full model carries the shapes).
        shapes: robot shapes (``link`` set), then environment shapes (``link`` None), in geometry order.
        pairs: (P, 2) indices into ``shapes`` of every checked pair.
        allowed: (link_a, link_b, reason) of every pair of links not checked and why.
        intended: names of environment shapes whose contact is expected (reported, never refused).
        source: where the robot shapes came from.
        unchecked: ``"link/element: reason"`` of every collision element not checked (a mesh not
            found, an unknown geometry): counted in every summary, never "ok".
    """

    robot: RobotSpec
    shapes: tuple[Shape, ...]
    pairs: np.ndarray
    allowed: tuple[tuple[str, str, str], ...]
    intended: frozenset[str] = frozenset()
    source: str = ""
    unchecked: tuple[str, ...] = ()
    geom_model: Any = field(init=False, repr=False)
    joint_of: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        names = [s.name for s in self.shapes]
        if len(set(names)) != len(names):
            raise InputError(f"collision geometry: shape names must be unique, got {names}")
        pairs = np.asarray(self.pairs, dtype=int).reshape(-1, 2)
        if pairs.size and (pairs.min() < 0 or pairs.max() >= len(self.shapes)):
            raise InputError("collision geometry: a pair index is out of range")
        model = self.robot.full_model
        gm = pin.GeometryModel()
        joints = []
        for shape in self.shapes:
            if shape.link is None:
                parent_joint, parent_frame, base = 0, 0, pin.SE3.Identity()
            else:
                if not model.existFrame(shape.link, pin.FrameType.BODY):
                    raise InputError(f"collision shape {shape.name!r}: link {shape.link!r} is not in robot "
                                     f"{self.robot.name!r}; name one of its links")
                parent_frame = model.getFrameId(shape.link, pin.FrameType.BODY)
                parent_joint, base = model.frames[parent_frame].parentJoint, model.frames[parent_frame].placement
            rot, xyz = shape.placement()
            obj = pin.GeometryObject(shape.name, parent_joint, parent_frame, base * pin.SE3(rot, xyz),
                                     shape.coal_geometry())
            gm.addGeometryObject(obj)
            joints.append(parent_joint)
        for a, b in pairs:
            gm.addCollisionPair(pin.CollisionPair(int(a), int(b)))
        object.__setattr__(self, "pairs", pairs)
        object.__setattr__(self, "geom_model", gm)
        object.__setattr__(self, "joint_of", np.array(joints, dtype=int))

    @property
    def n_pairs(self) -> int:
        """Number of checked pairs P."""
        return int(self.pairs.shape[0])

    def pair_names(self) -> list[str]:
        """``"a | b"`` for every checked pair (shape names)."""
        return [f"{self.shapes[a].name} | {self.shapes[b].name}" for a, b in self.pairs]

    def intended_mask(self) -> np.ndarray:
        """(P,) True for pairs with an intended-contact environment shape."""
        return np.array([self.shapes[a].name in self.intended or self.shapes[b].name in self.intended
                         for a, b in self.pairs], dtype=bool)

    def create_data(self) -> Any:
        """A pinocchio GeometryData with signed distances (negative: penetration depth) enabled."""
        gd = pin.GeometryData(self.geom_model)
        for req in gd.distanceRequests:
            req.enable_signed_distance = True
            req.gjk_tolerance = 1e-9  # m: coal's default (1e-6) makes box distances jitter by ~1e-7 m
        return gd

    def to_dict(self) -> dict:
        """JSON-friendly: source, shapes, checked pairs, allowed pairs with reasons."""
        return {"source": self.source, "unchecked": list(self.unchecked), "n_unchecked": len(self.unchecked),
                "shapes": [s.to_dict() for s in self.shapes], "pairs": self.pair_names(),
                "allowed": [{"a": a, "b": b, "reason": r} for a, b, r in self.allowed],
                "intended_contact": sorted(self.intended)}


def _joint_distance(model: pin.Model, a: int, b: int) -> int:
    """Number of joints on the tree path between the bodies of joints a and b."""
    def chain(j: int) -> list[int]:
        out = [j]
        while j != 0:
            j = model.parents[j]
            out.append(j)
        return out

    ca, cb = chain(a), chain(b)
    common = next(j for j in ca if j in cb)
    return ca.index(common) + cb.index(common)


def _reference_q(robot: RobotSpec) -> np.ndarray:
    """Full-model configuration with every joint at 0, or at its nearest limit when 0 is outside."""
    model = robot.full_model
    q = pin.neutral(model)
    return np.minimum(np.maximum(q, model.lowerPositionLimit), model.upperPositionLimit)


def _reference_distance(gm: Any, gd: Any, i: int, j: int) -> float:
    """Signed distance [m] of shapes i and j at the placements in ``gd`` (the reference pose)."""
    import coal

    req = coal.DistanceRequest()
    req.enable_signed_distance = True
    return float(coal.distance(gm.geometryObjects[i].geometry, gd.oMg[i], gm.geometryObjects[j].geometry, gd.oMg[j],
                               req, coal.DistanceResult()))


def _exclusion(model: pin.Model, shapes: list[Shape], joint_of: np.ndarray, i: int, j: int,
               user: set[frozenset[str]], at_reference: Any) -> str | None:
    """Why pair (i, j) is not checked (rules 1-5 of the module docstring), or None: it is checked."""
    si, sj = shapes[i], shapes[j]
    li, lj = si.link or si.name, sj.link or sj.name
    if si.link is None and sj.link is None:
        return "two environment shapes"
    if joint_of[i] == joint_of[j]:
        return "same rigid body"
    if frozenset((li, lj)) in user or frozenset((si.name, sj.name)) in user:
        return "listed under allow"
    if si.link is None or sj.link is None:
        return None
    gap = _joint_distance(model, int(joint_of[i]), int(joint_of[j]))
    if gap == 1:
        return "parent and child"
    d = at_reference(i, j)
    if gap == 2 and d < NEAR_M:
        return f"two joints apart, {d:.3f} m at the reference pose (< {NEAR_M:g} m)"
    if d <= CONTACT_M:
        return f"in contact at the reference pose ({d:.3f} m)"
    return None


def collision_geometry(robot: RobotSpec, environment: Iterable[Shape] = (), collision: str | Path | None = None,
                       allow: Iterable[tuple[str, str]] = (), intended: Iterable[str] = (),
                       package_dirs: Iterable[str | Path] = ()) -> CollisionGeometry:
    """The collision geometry of a robot (see the module docstring for sources and the pair rule).

    Args:
        robot: the robot.
        environment: world-fixed shapes (``link`` None), e.g. from :func:`load_environment`.
        collision: a collision YAML replacing or extending the robot's own shapes (``--collision``).
        allow: further (link or shape name, link or shape name) pairs not to check.
        intended: environment shape names whose contact is expected (reported, not refused).
        package_dirs: folders holding the packages ``package://`` mesh URIs name (``--package-dir``).

    Raises:
        InputError: a bad file or shape, a shape on an unknown link.
    """
    own = robot_shapes(robot, collision, tuple(Path(p) for p in package_dirs))
    named = [Shape(**{**s.__dict__, "name": f"{s.link}/{s.name}"}) for s in own.shapes]
    env = list(environment)
    for s in env:
        if s.link is not None:
            raise InputError(f"environment shape {s.name!r} is attached to link {s.link!r}; environment shapes "
                             "are fixed in the world")
    all_shapes = named + env
    model = robot.full_model
    provisional = CollisionGeometry(robot, tuple(all_shapes), np.zeros((0, 2), dtype=int), ())
    gm, gd = provisional.geom_model, provisional.create_data()
    pin.updateGeometryPlacements(model, model.createData(), gm, gd, _reference_q(robot))
    user = {frozenset(p) for p in [*allow, *own.allow]}
    pairs, allowed = [], {}
    for i, j in itertools.combinations(range(len(all_shapes)), 2):
        why = _exclusion(model, all_shapes, provisional.joint_of, i, j, user,
                         lambda a, b: _reference_distance(gm, gd, a, b))
        if why is None:
            pairs.append((i, j))
        elif why != "two environment shapes" and not (why == "same rigid body" and all_shapes[i].link ==
                                                      all_shapes[j].link):
            allowed[_link_key(all_shapes[i], all_shapes[j])] = why
    for a, b in pairs:  # a link pair with one checked shape pair is not "allowed"
        allowed.pop(_link_key(all_shapes[a], all_shapes[b]), None)
    return CollisionGeometry(robot, tuple(all_shapes), np.array(pairs, dtype=int).reshape(-1, 2),
                             tuple((a, b, r) for (a, b), r in sorted(allowed.items())), frozenset(intended),
                             own.source, own.unchecked)


def _link_key(a: Shape, b: Shape) -> tuple[str, str]:
    return tuple(sorted((a.link or a.name, b.link or b.name)))  # type: ignore[return-value]
