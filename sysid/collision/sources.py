"""Where a robot's collision shapes come from: a collision YAML, the URDF's ``<collision>`` elements, or both.

* A bundled robot: ``data/robots/<name>/collision.yaml``.
* Any other URDF: its ``<collision>`` elements. A box, sphere or capsule is that shape; a
  cylinder becomes the capsule of the same radius and axis segment (which contains it); a
  mesh is checked as its convex hull, the file found by :class:`sysid.model.meshes.MeshResolver`
  (``--package-dir``, ``ROS_PACKAGE_PATH``, paths relative to the URDF). An element that
  cannot be checked (a mesh not found or unreadable, an unknown geometry) is listed in
  :attr:`RobotShapes.unchecked` with the reason: every summary counts it.
* ``--collision FILE``: a collision YAML::

      mode: replace          # replace (default): these shapes are the robot's whole geometry;
                             # extend: the robot's own shapes are kept for every link not listed
                             # here, a listed link has these instead (mapped to []: none)
      links:
        forearm_link:
          - {name: forearm, capsule: {radius: 0.05, from: [0, 0, 0], to: [0, 0, 0.39]}}
          - {name: housing, mesh: {file: meshes/forearm.stl}}   # relative to this file
      allow: [[base_link, shoulder_link]]                      # pairs never checked
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from sysid import yaml12
from sysid.collision.shapes import Shape, mesh_hull, parse_shape, rpy_matrix
from sysid.errors import FileFormatError, InputError
from sysid.model.meshes import MeshResolver
from sysid.model.xml_text import parse_xml
from sysid.paths import read_input_text

__all__ = ["RobotShapes", "load_collision_yaml", "robot_shapes", "urdf_collision_shapes"]

#: ``mode:`` values of a collision YAML.
MODES: tuple[str, ...] = ("replace", "extend")


@dataclass(frozen=True)
class RobotShapes:
    """The shapes on a robot's links and what could not be checked.

    Attributes:
        shapes: shapes in link frames (``link`` set).
        allow: (link or shape, link or shape) pairs never checked.
        source: where they came from, for every summary.
        unchecked: ``"link/element: reason"`` of every collision element that is not checked.
    """

    shapes: tuple[Shape, ...]
    allow: tuple[tuple[str, str], ...] = ()
    source: str = "none"
    unchecked: tuple[str, ...] = ()


def read_yaml(path: str | Path, what: str) -> Any:
    """Parsed YAML of a file; one line naming the file when it cannot be read or parsed."""
    path = Path(path)
    try:
        if not path.exists():
            raise FileNotFoundError(2, "No such file or directory", str(path))
        return yaml12.safe_load(read_input_text(path, what=what))  # a regular file within the size limit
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


def load_collision_yaml(path: str | Path, package_dirs: tuple[Path, ...] = ()
                        ) -> tuple[list[Shape], list[tuple[str, str]]]:
    """Robot shapes and allowed pairs from a collision YAML (see the module docstring).

    Raises:
        FileFormatError: unreadable file, bad structure or shape (one line naming the entry).
    """
    return _load_yaml(path, package_dirs)[:2]


def _load_yaml(path: str | Path, package_dirs: tuple[Path, ...] = ()
               ) -> tuple[list[Shape], list[tuple[str, str]], str, list[str]]:
    """(shapes, allow, mode, links listed) of a collision YAML."""
    data = read_yaml(path, "collision geometry")
    if not isinstance(data, Mapping) or not isinstance(data.get("links"), Mapping):
        raise FileFormatError(f"{path}: expected a mapping with 'links: {{LINK: [shapes]}}'")
    unknown = sorted(set(data) - {"links", "allow", "mode"})
    if unknown:
        raise FileFormatError(f"{path}: unknown key(s) {unknown}; expected 'links' and optional 'allow', 'mode'")
    mode = str(data.get("mode", "replace"))
    if mode not in MODES:
        raise FileFormatError(f"{path}: mode must be one of {list(MODES)}, got {mode!r}")
    resolver = MeshResolver(Path(path).parent, tuple(package_dirs))
    shapes = []
    for link, entries in data["links"].items():
        if not isinstance(entries, list):
            raise FileFormatError(f"{path}: links.{link} must be a list of shapes")
        for k, entry in enumerate(entries):
            shapes.append(parse_shape(entry, f"{path}: links.{link}[{k}]", link=str(link), default_name=f"shape{k}",
                                      resolve=resolver.resolve))
    return shapes, _pairs(data.get("allow"), f"{path}"), mode, [str(k) for k in data["links"]]


def _origin(element: ET.Element | None) -> tuple[np.ndarray, np.ndarray]:
    if element is None:
        return np.eye(3), np.zeros(3)
    xyz = np.array([float(v) for v in element.get("xyz", "0 0 0").split()])
    rpy = np.array([float(v) for v in element.get("rpy", "0 0 0").split()])
    return rpy_matrix(rpy), xyz


def _mesh_shape(child: ET.Element, name: str, link: str, rot: np.ndarray, xyz: np.ndarray,
                resolver: MeshResolver) -> tuple[Shape | None, str]:
    """The convex hull of a ``<mesh>`` element, or (None, why it is not checked)."""
    filename = child.get("filename", "")
    path = resolver.resolve(filename)
    if path is None:
        return None, f"mesh {resolver.why_not(filename)}"
    scale = np.array([float(v) for v in child.get("scale", "1 1 1").split()])
    try:
        points = mesh_hull(path, scale if scale.size == 3 else np.full(3, scale[0]), rot, xyz)
    except FileFormatError as exc:
        return None, f"mesh {exc}"
    return Shape(name, "convex", link, points=points, file=str(path)), ""


def urdf_collision_shapes(urdf: str, where: str = "URDF", skipped: list[str] | None = None,
                          resolver: MeshResolver | None = None) -> list[Shape]:
    """The ``<collision>`` elements of a URDF as shapes (link frames).

    Args:
        urdf: the URDF text.
        where: its name, for messages.
        skipped: when given, elements that cannot be checked are listed here (``"link/name: reason"``)
            instead of refused.
        resolver: finds mesh files; None: meshes cannot be checked.

    Raises:
        InputError: an element that cannot be checked and ``skipped`` is None.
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
            lname = link.get("name") or ""
            why = ""
            if tag == "box":
                size = np.array([float(v) for v in child.get("size", "").split()])
                shapes.append(Shape(name, "box", lname, size=size, points=xyz[None, :], rotation=rot))
            elif tag == "sphere":
                shapes.append(Shape(name, "sphere", lname, radius=float(child.get("radius", "nan")),
                                    points=xyz[None, :]))
            elif tag in ("cylinder", "capsule"):
                half, axis = 0.5 * float(child.get("length", "nan")), rot[:, 2]
                shapes.append(Shape(name, "capsule", lname, radius=float(child.get("radius", "nan")),
                                    points=np.vstack([xyz - half * axis, xyz + half * axis])))
            elif tag == "mesh" and resolver is not None:
                shape, why = _mesh_shape(child, name, lname, rot, xyz, resolver)
                if shape is not None:
                    shapes.append(shape)
            else:
                why = f"geometry {tag!r} is not supported (box, sphere, cylinder, capsule, mesh)"
            if why and skipped is None:
                raise InputError(f"{where}: link {lname} collision {name}: {why}; describe the link in a collision "
                                 "YAML (--collision FILE)")
            if why:
                skipped.append(f"{lname}/{name}: {why}")
    return shapes


def _own_shapes(robot: Any, package_dirs: tuple[Path, ...]) -> RobotShapes:
    """The shapes a robot declares itself: its bundled collision.yaml, or its URDF's elements."""
    if robot.source.startswith("bundled:"):
        from sysid.model.bundled import robot_dir

        path = robot_dir(robot.source.split(":", 1)[1]) / "collision.yaml"
        if not path.is_file():
            return RobotShapes(())
        shapes, allow = load_collision_yaml(path)
        return RobotShapes(tuple(shapes), tuple(allow), f"{robot.source}/collision.yaml")
    skipped: list[str] = []
    resolver = MeshResolver.for_source(robot.source, package_dirs)
    shapes = urdf_collision_shapes(robot.urdf, robot.source or robot.name, skipped, resolver)
    source = f"{robot.source or robot.name} <collision>" if shapes or skipped else "none"
    return RobotShapes(tuple(shapes), (), source, tuple(skipped))


def robot_shapes(robot: Any, collision: str | Path | None = None, package_dirs: tuple[Path, ...] = ()
                 ) -> RobotShapes:
    """The robot's shapes: its own (see the module docstring), replaced or extended by ``collision``.

    Args:
        robot: the :class:`sysid.model.RobotSpec`.
        collision: a collision YAML (``--collision``), or None.
        package_dirs: folders holding the packages that ``package://`` URIs name (``--package-dir``).
    """
    package_dirs = tuple(Path(p) for p in package_dirs)
    if collision is None:
        return _own_shapes(robot, package_dirs)
    shapes, allow, mode, listed = _load_yaml(collision, package_dirs)
    if mode == "replace":
        return RobotShapes(tuple(shapes), tuple(allow), str(collision))
    own = _own_shapes(robot, package_dirs)
    kept = [s for s in own.shapes if s.link not in listed]
    unchecked = tuple(u for u in own.unchecked if u.split("/", 1)[0] not in listed)
    return RobotShapes(tuple(kept + shapes), own.allow + tuple(allow), f"{own.source} + {collision}", unchecked)
