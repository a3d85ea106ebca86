"""Collision shapes: capsules, spheres, boxes, half-spaces and convex hulls, read from a small YAML mapping.

A shape is attached to a link of the robot (its pose in the link frame) or, for an
environment shape, to the world (the robot's base frame). The YAML forms, lengths in metres,
angles in degrees::

    {name: upper_arm, capsule: {radius: 0.04, from: [0, 0, 0], to: [0, 0, -0.2]}}
    {name: head, sphere: {radius: 0.09, center: [0, 0, 0.56]}}
    {name: chest, box: {size: [0.2, 0.26, 0.5], center: [0, 0, 0.2], rpy_deg: [0, 0, 0]}}
    {name: table, plane: {normal: [0, 0, 1], offset: -0.3}}     # solid where normal·x <= offset
    {name: body, ellipsoid: {radii: [0.15, 0.25, 2.0], center: [0.4, 0, 0]}}   # semi-axes along x, y, z
    {name: forearm, mesh: {file: meshes/forearm.stl, scale: [1, 1, 1], center: [0, 0, 0], rpy_deg: [0, 0, 0]}}
    {name: tool, convex: {points: [[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.1]]}}

A ``mesh`` is checked as its convex hull (coal's qhull), from its file (STL, OBJ, DAE: what
coal's assimp reads) found as a URDF mesh is (:class:`sysid.model.meshes.MeshResolver`:
``package://``, relative to the YAML or URDF, ``file://``); ``scale`` multiplies the file's
coordinates, ``center`` and ``rpy_deg`` place it in the link frame. A ``convex`` is the hull of
the points given. Both become a shape of kind ``convex`` holding the hull's vertices.

A capsule is the set of points within ``radius`` of the segment ``from → to``; the plane is a
half-space (everything on the side opposite the normal is solid). :meth:`Shape.coal_geometry`
and :meth:`Shape.placement` give what coal and pinocchio need.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sysid.errors import FileFormatError, InputError

__all__ = ["KINDS", "OPTIONAL", "Shape", "convex_hull", "mesh_hull", "parse_shape", "rpy_matrix"]

#: The shape kinds and their required keys.
KINDS: dict[str, tuple[str, ...]] = {"capsule": ("radius", "from", "to"), "sphere": ("radius", "center"),
                                     "box": ("size", "center"), "plane": ("normal", "offset"),
                                     "ellipsoid": ("radii", "center"), "convex": ("points",),
                                     "mesh": ("file",)}

#: Optional keys per kind.
OPTIONAL: dict[str, frozenset[str]] = {"box": frozenset({"rpy_deg"}),
                                       "mesh": frozenset({"scale", "center", "rpy_deg"})}


def rpy_matrix(rpy: np.ndarray) -> np.ndarray:
    """Rotation R = Rz(yaw)·Ry(pitch)·Rx(roll) (URDF convention) of angles (3,) [rad], shape (3, 3)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def convex_hull(points: np.ndarray) -> Any:
    """The coal ``Convex`` hull of points (K, 3) [m] (qhull; coal's GJK then walks its vertex graph)."""
    import coal

    return coal.Convex.convexHull([np.asarray(p, dtype=float) for p in points], False, "Qt")


@functools.lru_cache(maxsize=64)
def _hull_vertices(path: str, mtime_ns: int, scale: tuple[float, float, float]) -> np.ndarray:
    import coal

    try:
        mesh = coal.MeshLoader().load(path, np.array(scale, dtype=float))
    except Exception as exc:  # coal/assimp raise plain RuntimeErrors for unreadable files
        raise FileFormatError(f"{path}: coal cannot read this mesh ({str(exc).splitlines()[0][:120]}); "
                              "give an STL, OBJ or DAE file, or describe the link with shapes") from None
    if mesh.num_vertices < 4:
        raise FileFormatError(f"{path}: the mesh has {mesh.num_vertices} vertices, a convex hull needs 4; "
                              "describe the link with shapes instead")
    mesh.buildConvexHull(False, "Qt")
    hull = np.array(mesh.convex.points(), dtype=float)
    hull.setflags(write=False)
    return hull


def mesh_hull(path: str | Path, scale: np.ndarray | None = None, rotation: np.ndarray | None = None,
              translation: np.ndarray | None = None) -> np.ndarray:
    """Vertices (K, 3) [m] of a mesh file's convex hull, scaled, then placed by ``rotation·v + translation``.

    Raises:
        FileFormatError: coal cannot read the file, or it has fewer than 4 vertices.
    """
    path = Path(path)
    sc = (1.0, 1.0, 1.0) if scale is None else tuple(float(v) for v in scale)
    hull = _hull_vertices(str(path.resolve()), path.stat().st_mtime_ns, sc)  # cached: one qhull per file and scale
    rot = np.eye(3) if rotation is None else np.asarray(rotation, dtype=float)
    xyz = np.zeros(3) if translation is None else np.asarray(translation, dtype=float)
    return hull @ rot.T + xyz


def _axis_rotation(axis: np.ndarray) -> np.ndarray:
    """A rotation whose z column is the unit vector ``axis`` (3,)."""
    z = axis / np.linalg.norm(axis)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


@dataclass(frozen=True)
class Shape:
    """One convex collision shape.

    Attributes:
        name: unique name (``<link>/<name>`` for robot shapes once attached).
        kind: one of :data:`KINDS`.
        link: the link it is rigidly attached to; None for an environment shape (world frame).
        radius: capsule or sphere radius [m].
        points: capsule end points ``from``, ``to`` (2, 3) [m]; a sphere's or box's centre (1, 3) [m];
            a convex hull's vertices (K, 3) [m] in the parent frame.
        size: box edge lengths, or ellipsoid semi-axes (3,) [m].
        rotation: box orientation (3, 3) in its frame.
        normal: plane unit normal (3,); offset: plane offset [m] (solid where normal·x <= offset).
        file: the mesh file a convex hull was computed from ("" for the other kinds).
    """

    name: str
    kind: str
    link: str | None = None
    radius: float = 0.0
    points: np.ndarray = field(default_factory=lambda: np.zeros((1, 3)))
    size: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    normal: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    offset: float = 0.0
    file: str = ""

    def __post_init__(self) -> None:
        if self.kind not in KINDS or self.kind == "mesh":
            raise InputError(f"shape {self.name!r}: kind must be one of {list(KINDS)}, got {self.kind!r}")
        if self.kind in ("capsule", "sphere") and not (math.isfinite(self.radius) and self.radius > 0):
            raise InputError(f"shape {self.name!r}: radius must be > 0 m, got {self.radius!r}")
        if self.kind in ("box", "ellipsoid") and not (np.all(np.isfinite(self.size)) and np.all(np.asarray(self.size) > 0)):
            raise InputError(f"shape {self.name!r}: box size must be 3 lengths > 0 m, got {list(self.size)}")
        if self.kind == "plane" and not (abs(np.linalg.norm(self.normal) - 1.0) < 1e-9 and math.isfinite(self.offset)):
            raise InputError(f"shape {self.name!r}: plane needs a unit normal and a finite offset")
        if self.kind == "convex" and (np.ndim(self.points) != 2 or np.shape(self.points)[0] < 4
                                      or np.shape(self.points)[1] != 3):
            raise InputError(f"shape {self.name!r}: a convex hull needs at least 4 points (K, 3), got "
                             f"shape {np.shape(self.points)}")
        if not np.all(np.isfinite(self.points)):
            raise InputError(f"shape {self.name!r}: non-finite position")

    @property
    def length(self) -> float:
        """Capsule segment length [m] (0 for other kinds)."""
        return float(np.linalg.norm(self.points[1] - self.points[0])) if self.kind == "capsule" else 0.0

    def placement(self) -> tuple[np.ndarray, np.ndarray]:
        """Pose of the coal geometry in its parent frame: rotation (3, 3), translation (3,) [m]."""
        if self.kind == "capsule":
            a, b = self.points
            if self.length < 1e-12:
                return np.eye(3), a.copy()
            return _axis_rotation(b - a), 0.5 * (a + b)
        if self.kind in ("sphere", "ellipsoid"):
            return np.eye(3), self.points[0].copy()
        if self.kind == "box":
            return np.asarray(self.rotation, dtype=float), self.points[0].copy()
        return np.eye(3), np.zeros(3)

    def coal_geometry(self) -> Any:
        """The coal shape (``coal.Capsule(radius, length)`` along its local z, ``Sphere``, ``Box``, ``Halfspace``)."""
        import coal

        if self.kind == "capsule":
            return coal.Capsule(self.radius, self.length) if self.length > 1e-12 else coal.Sphere(self.radius)
        if self.kind == "sphere":
            return coal.Sphere(self.radius)
        if self.kind == "box":
            return coal.Box(*map(float, self.size))
        if self.kind == "ellipsoid":
            return coal.Ellipsoid(*map(float, self.size))
        if self.kind == "convex":
            return convex_hull(self.points)
        return coal.Halfspace(np.asarray(self.normal, dtype=float), float(self.offset))

    def extent(self) -> float:
        """Largest distance of a point of the shape from its parent frame's origin [m] (inf for a plane)."""
        if self.kind == "capsule":
            return float(np.max(np.linalg.norm(self.points, axis=1)) + self.radius)
        if self.kind == "sphere":
            return float(np.linalg.norm(self.points[0]) + self.radius)
        if self.kind == "box":
            return float(np.linalg.norm(self.points[0]) + 0.5 * np.linalg.norm(self.size))
        if self.kind == "ellipsoid":
            return float(np.linalg.norm(self.points[0]) + np.max(self.size))
        if self.kind == "convex":
            return float(np.max(np.linalg.norm(self.points, axis=1)))
        return math.inf

    def to_dict(self) -> dict:
        """JSON-friendly description (the YAML form, lengths in m)."""
        out: dict[str, Any] = {"name": self.name, "kind": self.kind, "link": self.link}
        if self.kind == "capsule":
            out.update(radius=self.radius, **{"from": self.points[0].tolist(), "to": self.points[1].tolist()})
        elif self.kind == "sphere":
            out.update(radius=self.radius, center=self.points[0].tolist())
        elif self.kind == "ellipsoid":
            out.update(radii=list(map(float, self.size)), center=self.points[0].tolist())
        elif self.kind == "box":
            out.update(size=list(map(float, self.size)), center=self.points[0].tolist(),
                       rotation=np.asarray(self.rotation).tolist())
        elif self.kind == "convex":
            out.update(file=self.file, n_vertices=int(len(self.points)))
        else:
            out.update(normal=list(map(float, self.normal)), offset=self.offset)
        return out


def _vector(value: Any, n: int, what: str) -> np.ndarray:
    try:
        out = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        out = np.array([])
    if out.shape != (n,) or not np.all(np.isfinite(out)):
        raise FileFormatError(f"{what}: expected {n} numbers, got {value!r}")
    return out


def _number(value: Any, what: str) -> float:
    try:
        out = float(value)
    except (TypeError, ValueError):
        out = math.nan
    if not math.isfinite(out):
        raise FileFormatError(f"{what}: expected a number, got {value!r}")
    return out


def parse_shape(entry: Any, where: str, link: str | None = None, default_name: str = "shape",
                resolve: Callable[[str], Path | None] | None = None) -> Shape:
    """One shape from its YAML mapping (see the module docstring).

    Args:
        entry: ``{name: ..., <kind>: {...}}``.
        where: file and position for messages (e.g. ``env.yaml: environment[2]``).
        link: the link it is attached to (None: the world).
        default_name: name when the entry has none.
        resolve: finds a ``mesh`` entry's file (``MeshResolver.resolve``); None: meshes are refused.

    Raises:
        InputError: not a mapping, no or several kinds, a missing or bad field, a mesh not found.
    """
    if not isinstance(entry, Mapping):
        raise FileFormatError(f"{where}: a shape is a mapping like {{name: table, plane: {{normal: [0, 0, 1], "
                         f"offset: 0}}}}, got {entry!r}")
    kinds = [k for k in entry if k in KINDS]
    unknown = sorted(set(entry) - set(KINDS) - {"name"})
    if unknown or len(kinds) != 1:
        raise FileFormatError(f"{where}: expected 'name' and exactly one of {list(KINDS)}, got keys {sorted(entry)}")
    kind = kinds[0]
    spec = entry[kind]
    if not isinstance(spec, Mapping):
        raise FileFormatError(f"{where}: {kind} needs a mapping of {list(KINDS[kind])}")
    optional = OPTIONAL.get(kind, frozenset())
    missing = [k for k in KINDS[kind] if k not in spec]
    extra = sorted(set(spec) - set(KINDS[kind]) - optional)
    if missing or extra:
        raise FileFormatError(f"{where}: {kind} needs {list(KINDS[kind])}" + (f" (and optional {sorted(optional)})"
                              if optional else "") + f"; missing {missing}, unknown {extra}")
    name = str(entry.get("name", default_name))
    if kind in ("mesh", "convex"):
        return _parse_hull(kind, spec, name, where, link, resolve)
    if kind == "capsule":
        pts = np.vstack([_vector(spec["from"], 3, f"{where}: capsule.from"), _vector(spec["to"], 3, f"{where}: capsule.to")])
        return Shape(name, kind, link, radius=_number(spec["radius"], f"{where}: capsule.radius"), points=pts)
    if kind == "sphere":
        return Shape(name, kind, link, radius=_number(spec["radius"], f"{where}: sphere.radius"),
                     points=_vector(spec["center"], 3, f"{where}: sphere.center")[None, :])
    if kind == "box":
        rpy = np.radians(_vector(spec.get("rpy_deg", [0, 0, 0]), 3, f"{where}: box.rpy_deg"))
        return Shape(name, kind, link, size=_vector(spec["size"], 3, f"{where}: box.size"),
                     points=_vector(spec["center"], 3, f"{where}: box.center")[None, :], rotation=rpy_matrix(rpy))
    if kind == "ellipsoid":
        return Shape(name, kind, link, size=_vector(spec["radii"], 3, f"{where}: ellipsoid.radii"),
                     points=_vector(spec["center"], 3, f"{where}: ellipsoid.center")[None, :])
    normal = _vector(spec["normal"], 3, f"{where}: plane.normal")
    norm = float(np.linalg.norm(normal))
    if norm < 1e-12:
        raise FileFormatError(f"{where}: plane.normal must not be zero")
    return Shape(name, kind, link, normal=normal / norm, offset=_number(spec["offset"], f"{where}: plane.offset") / norm)


def _parse_hull(kind: str, spec: Mapping, name: str, where: str, link: str | None,
                resolve: Callable[[str], Path | None] | None) -> Shape:
    """A ``convex`` (points given) or ``mesh`` (the hull of a file) entry as a shape of kind ``convex``."""
    if kind == "convex":
        try:
            pts = np.array(spec["points"], dtype=float)
        except (TypeError, ValueError):
            pts = np.zeros((0, 0))
        if pts.ndim != 2 or pts.shape[1:] != (3,) or len(pts) < 4 or not np.all(np.isfinite(pts)):
            raise FileFormatError(f"{where}: convex.points must be at least 4 points [x, y, z] in m, got "
                                  f"{spec['points']!r}"[:300])
        return Shape(name, "convex", link, points=np.array(convex_hull(pts).points(), dtype=float))
    filename = str(spec["file"])
    path = None if resolve is None else resolve(filename)
    if path is None:
        raise FileFormatError(f"{where}: mesh file {filename!r} not found (relative paths start at the YAML's "
                              "folder; package:// needs --package-dir or ROS_PACKAGE_PATH)")
    scale = _vector(spec.get("scale", [1, 1, 1]), 3, f"{where}: mesh.scale")
    rot = rpy_matrix(np.radians(_vector(spec.get("rpy_deg", [0, 0, 0]), 3, f"{where}: mesh.rpy_deg")))
    center = _vector(spec.get("center", [0, 0, 0]), 3, f"{where}: mesh.center")
    return Shape(name, "convex", link, points=mesh_hull(path, scale, rot, center), file=str(path))
