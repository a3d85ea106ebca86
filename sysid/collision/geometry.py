"""A robot's collision geometry: shapes per link, environment shapes, and the pairs that are checked.

Where the shapes come from:

* a bundled robot: ``data/robots/<name>/collision.yaml`` (capsules from the link dimensions
  its README assumes);
* any other URDF: its ``<collision>`` elements (box, sphere, cylinder — as the capsule that
  contains it — and capsule); meshes are not checked, and the geometry's ``source`` says so;
* either can be replaced by a collision YAML (``links: {LINK: [shapes]}, allow: [[A, B]]``)
  and extended by environment shapes (:mod:`sysid.collision.environment`).

Which pairs are checked (the allowed-pairs rule, documented in README.md):

1. shapes on the same rigid body (same pinocchio joint) never;
2. links one joint apart (parent and child) never — they meet at their joint by construction;
3. links two joints apart only if their clearance at the reference pose (every joint at 0, or
   at the nearest limit) is at least :data:`NEAR_M` (the default margin, 3 cm): the link between
   them holds such a pair together (an elbow housing makes upper arm and forearm touch at every
   pose, ever6's shoulder housing stays 2.8 cm from its upper arm at every pose);
4. pairs listed under ``allow:`` never;
5. every other pair of robot links, and every environment shape against every moving link.

Everything is computed on the robot's full model (locked joints at their lock angles), so a
locked joint's links are still where they are.
"""

from __future__ import annotations

import itertools
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import yaml

from sysid.collision.shapes import Shape, parse_shape, rpy_matrix
from sysid.errors import FileFormatError, InputError
from sysid.model.robot import RobotSpec
from sysid.model.xml_text import parse_xml
from sysid.paths import read_input_text

__all__ = ["NEAR_M", "CollisionGeometry", "collision_geometry", "load_collision_yaml", "urdf_collision_shapes"]


#: Rule 3's threshold [m]: links two joints apart closer than this at the reference pose are not checked.
NEAR_M: float = 0.03


def _read_yaml(path: str | Path, what: str) -> Any:
    path = Path(path)
    try:
        if not path.exists():
            raise FileNotFoundError(2, "No such file or directory", str(path))
        return yaml.safe_load(read_input_text(path, what=what))  # a regular file within the size limit
    except OSError as exc:
        raise FileFormatError(f"{path}: cannot read the {what} ({exc.strerror or exc}); check the path") from None
    except yaml.YAMLError as exc:
        raise FileFormatError(f"{path}: not valid YAML ({str(exc).splitlines()[0]}); fix the syntax") from None


def _pairs(value: Any, where: str) -> list[tuple[str, str]]:
    if value is None:
        return []
    if not isinstance(value, list) or not all(isinstance(p, list) and len(p) == 2 for p in value):
        raise FileFormatError(f"{where}: 'allow' must be a list of [link_a, link_b] pairs, got {value!r}")
    return [(str(a), str(b)) for a, b in value]


def load_collision_yaml(path: str | Path) -> tuple[list[Shape], list[tuple[str, str]]]:
    """Robot shapes and allowed pairs from a collision YAML (``links: {LINK: [shapes]}, allow: [...]``).

    Raises:
        FileFormatError: unreadable file, bad structure or shape (one line naming the entry).
    """
    data = _read_yaml(path, "collision geometry")
    if not isinstance(data, Mapping) or not isinstance(data.get("links"), Mapping):
        raise FileFormatError(f"{path}: expected a mapping with 'links: {{LINK: [shapes]}}'")
    unknown = sorted(set(data) - {"links", "allow"})
    if unknown:
        raise FileFormatError(f"{path}: unknown key(s) {unknown}; expected 'links' and optional 'allow'")
    shapes = []
    for link, entries in data["links"].items():
        if not isinstance(entries, list):
            raise FileFormatError(f"{path}: links.{link} must be a list of shapes")
        for k, entry in enumerate(entries):
            shapes.append(parse_shape(entry, f"{path}: links.{link}[{k}]", link=str(link), default_name=f"shape{k}"))
    return shapes, _pairs(data.get("allow"), f"{path}")


def _origin(element: ET.Element | None) -> tuple[np.ndarray, np.ndarray]:
    if element is None:
        return np.eye(3), np.zeros(3)
    xyz = np.array([float(v) for v in element.get("xyz", "0 0 0").split()])
    rpy = np.array([float(v) for v in element.get("rpy", "0 0 0").split()])
    return rpy_matrix(rpy), xyz


def urdf_collision_shapes(urdf: str, where: str = "URDF", skipped: list[str] | None = None) -> list[Shape]:
    """The ``<collision>`` elements of a URDF as shapes (link frames).

    A cylinder becomes the capsule of the same radius and axis segment, which contains it (its
    caps add one radius beyond each end face: conservative).

    Args:
        urdf: the URDF text.
        where: its name, for messages.
        skipped: when given, meshes and unknown geometries are listed here instead of refused.

    Raises:
        InputError: a mesh or an unknown geometry and ``skipped`` is None (give a collision YAML instead).
    """
    root = parse_xml(urdf, where)
    shapes: list[Shape] = []
    for link in root.iter("link"):
        for k, col in enumerate(link.findall("collision")):
            name = col.get("name") or f"collision{k}"
            rot, xyz = _origin(col.find("origin"))
            geom = col.find("geometry")
            child = None if geom is None else next(iter(geom), None)
            tag = None if child is None else child.tag
            label = f"{where}: link {link.get('name')} collision {name}"
            if tag == "box":
                size = np.array([float(v) for v in child.get("size", "").split()])
                shapes.append(Shape(name, "box", link.get("name"), size=size, points=xyz[None, :], rotation=rot))
            elif tag == "sphere":
                shapes.append(Shape(name, "sphere", link.get("name"), radius=float(child.get("radius", "nan")),
                                    points=xyz[None, :]))
            elif tag in ("cylinder", "capsule"):
                radius, length = float(child.get("radius", "nan")), float(child.get("length", "nan"))
                half = 0.5 * length
                axis = rot[:, 2]
                pts = np.vstack([xyz - half * axis, xyz + half * axis])
                shapes.append(Shape(name, "capsule", link.get("name"), radius=radius, points=pts))
            elif skipped is not None:
                skipped.append(f"{link.get('name')}/{name} ({tag})")
            else:
                raise InputError(f"{label}: geometry {tag!r} is not supported (box, sphere, cylinder, capsule); "
                                 "describe the link with capsules in a collision YAML")
    return shapes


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
    """

    robot: RobotSpec
    shapes: tuple[Shape, ...]
    pairs: np.ndarray
    allowed: tuple[tuple[str, str, str], ...]
    intended: frozenset[str] = frozenset()
    source: str = ""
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
        return {"source": self.source, "shapes": [s.to_dict() for s in self.shapes], "pairs": self.pair_names(),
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


def collision_geometry(robot: RobotSpec, environment: Iterable[Shape] = (), collision: str | Path | None = None,
                       allow: Iterable[tuple[str, str]] = (), intended: Iterable[str] = ()) -> CollisionGeometry:
    """The collision geometry of a robot (see the module docstring for sources and the pair rule).

    Args:
        robot: the robot.
        environment: world-fixed shapes (``link`` None), e.g. from :func:`load_environment`.
        collision: a collision YAML replacing the robot's own shapes.
        allow: further (link or shape name, link or shape name) pairs not to check.
        intended: environment shape names whose contact is expected (reported, not refused).

    Raises:
        InputError: a bad file or shape, a shape on an unknown link.
    """
    allowed_links: list[tuple[str, str]] = list(allow)
    if collision is not None:
        shapes, extra = load_collision_yaml(collision)
        source = str(collision)
    elif robot.source.startswith("bundled:"):
        from sysid.model.bundled import robot_dir

        path = robot_dir(robot.source.split(":", 1)[1]) / "collision.yaml"
        shapes, extra = load_collision_yaml(path) if path.is_file() else ([], [])
        source = f"{robot.source}/collision.yaml" if path.is_file() else "none"
    else:
        skipped: list[str] = []
        shapes, extra = urdf_collision_shapes(robot.urdf, robot.source or robot.name, skipped), []
        source = f"{robot.source or robot.name} <collision>" if shapes else "none"
        if skipped:  # meshes: not checked, and the source says so (every report and summary shows it)
            source += f"; {len(skipped)} mesh/unsupported element(s) NOT checked: {', '.join(skipped[:3])}" + (
                ", ..." if len(skipped) > 3 else "")
    allowed_links += extra
    robot_shapes = [Shape(**{**s.__dict__, "name": f"{s.link}/{s.name}"}) for s in shapes]
    env = list(environment)
    for s in env:
        if s.link is not None:
            raise InputError(f"environment shape {s.name!r} is attached to link {s.link!r}; environment shapes "
                             "are fixed in the world")
    all_shapes = robot_shapes + env
    model = robot.full_model
    provisional = CollisionGeometry(robot, tuple(all_shapes), np.zeros((0, 2), dtype=int), ())
    joint_of = provisional.joint_of
    # distances at the reference pose, for rule 3
    gm, gd = provisional.geom_model, provisional.create_data()
    data = model.createData()
    pin.updateGeometryPlacements(model, data, gm, gd, _reference_q(robot))
    import coal

    user = {frozenset(p) for p in allowed_links}
    pairs, allowed = [], {}
    for i, j in itertools.combinations(range(len(all_shapes)), 2):
        si, sj = all_shapes[i], all_shapes[j]
        li, lj = si.link or si.name, sj.link or sj.name
        key = tuple(sorted((li, lj)))
        if si.link is None and sj.link is None:
            continue  # two environment shapes
        if joint_of[i] == joint_of[j]:
            if si.link is not None and sj.link is not None and li != lj:
                allowed[key] = "same rigid body"
            continue
        if frozenset((li, lj)) in user or frozenset((si.name, sj.name)) in user:
            allowed[key] = "listed under allow"
            continue
        if si.link is not None and sj.link is not None:
            gap = _joint_distance(model, int(joint_of[i]), int(joint_of[j]))
            if gap == 1:
                allowed[key] = "parent and child"
                continue
            if gap == 2:
                res = coal.DistanceResult()
                d = coal.distance(gm.geometryObjects[i].geometry, gd.oMg[i], gm.geometryObjects[j].geometry,
                                  gd.oMg[j], coal.DistanceRequest(), res)
                if d < NEAR_M:
                    allowed[key] = f"two joints apart, {d:.3f} m at the reference pose (< {NEAR_M:g} m)"
                    continue
        pairs.append((i, j))
    for a, b in pairs:  # a link pair with one checked shape pair is not "allowed"
        allowed.pop(tuple(sorted((all_shapes[a].link or all_shapes[a].name, all_shapes[b].link or all_shapes[b].name))),
                    None)
    return CollisionGeometry(robot, tuple(all_shapes), np.array(pairs, dtype=int).reshape(-1, 2),
                             tuple((a, b, r) for (a, b), r in sorted(allowed.items())), frozenset(intended), source)
