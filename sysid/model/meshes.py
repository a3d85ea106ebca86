"""Finding the mesh files a URDF names: ``package://`` URIs, ``file://`` URIs and relative paths.

ROS resolves ``package://pkg/rel/path`` from its package path; MuJoCo and coal do not. sysid
looks a package up, in this order:

1. in every folder given with ``--package-dir DIR`` (several allowed): DIR itself when it is
   the package (named ``pkg``, or its ``package.xml`` names ``pkg``), a sub-folder of DIR that
   is, or one two levels down (``DIR/src/pkg``);
2. the same in every folder of the environment variable ``ROS_PACKAGE_PATH`` (``:``-separated);
3. installed packages: ``share/`` of every ``AMENT_PREFIX_PATH`` prefix (ROS 2) and of the
   Python environment's ``cmeel.prefix`` (where ``pip install example-robot-data`` puts them);
4. in the folders above the URDF (a URDF inside its package's ``urdf/`` folder).

A relative path is relative to the URDF's folder; ``file:///abs/path`` is that path.
:class:`MeshResolver` answers both "where is it" and, for a mesh it cannot find, "why not"
in a form a message can quote.
"""

from __future__ import annotations

import functools
import os
import sys
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

__all__ = ["MUJOCO_MESH_SUFFIXES", "MeshResolver", "installed_shares", "resolve_mesh", "ros_package_path",
           "source_folder"]

#: Mesh formats MuJoCo reads (others, e.g. COLLADA .dae, it refuses).
MUJOCO_MESH_SUFFIXES: tuple[str, ...] = (".stl", ".obj", ".msh")

#: How deep below a package folder a package is searched for (``DIR/pkg``, ``DIR/src/pkg``).
_SEARCH_DEPTH: int = 2


def source_folder(source: str) -> Path | None:
    """The folder of the URDF a robot came from (None for bundled or generated robots)."""
    if not source or source.startswith("bundled:") or source.startswith("<"):
        return None
    path = Path(source)
    return path.parent if path.is_file() else None


def _manifest_name(folder: Path) -> str | None:
    manifest = folder / "package.xml"
    if not manifest.is_file():
        return None
    from sysid.errors import SysidError
    from sysid.model.xml_text import parse_xml, read_xml_text

    try:  # entities refused, size bounded: a package.xml is an input too
        return (parse_xml(read_xml_text(manifest, "package.xml"), str(manifest)).findtext("name") or "").strip() or None
    except (SysidError, OSError):
        return None


def _is_package(folder: Path, name: str) -> bool:
    return folder.is_dir() and (folder.name == name or _manifest_name(folder) == name)


def _search(root: Path, name: str, depth: int) -> Path | None:
    """``root`` or a folder at most ``depth`` levels below it that is package ``name``."""
    if _is_package(root, name):
        return root
    if depth <= 0 or not root.is_dir():
        return None
    direct = root / name
    if _is_package(direct, name):
        return direct
    try:
        children = sorted(p for p in root.iterdir() if p.is_dir() and not p.name.startswith("."))
    except OSError:
        return None
    for child in children:
        found = _search(child, name, depth - 1)
        if found is not None:
            return found
    return None


def _above(start: Path, name: str) -> Path | None:
    for folder in (start, *start.parents):
        if _is_package(folder, name):
            return folder
        if _is_package(folder / name, name):
            return folder / name
    return None


def ros_package_path() -> tuple[Path, ...]:
    """The folders of ``ROS_PACKAGE_PATH`` (empty when unset)."""
    return tuple(Path(p) for p in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p.strip())


@functools.lru_cache(maxsize=8)
def _installed_shares(ament: str, path: tuple[str, ...]) -> tuple[Path, ...]:
    shares = [Path(p) / "share" for p in ament.split(os.pathsep) if p.strip()]
    shares += [Path(p) / "cmeel.prefix" / "share" for p in path if p]
    seen: list[Path] = []
    for share in shares:
        if share.is_dir() and share not in seen:
            seen.append(share)
    return tuple(seen)


def installed_shares() -> tuple[Path, ...]:
    """``share/`` folders of installed packages: ``AMENT_PREFIX_PATH``'s and the Python environment's cmeel prefix."""
    return _installed_shares(os.environ.get("AMENT_PREFIX_PATH", ""), tuple(sys.path))


@dataclass(frozen=True)
class MeshResolver:
    """Where the meshes of one URDF are.

    Attributes:
        folder: the URDF's folder (relative paths, and packages above it); None for a generated URDF.
        package_dirs: folders given with ``--package-dir`` (searched before ``ROS_PACKAGE_PATH``).
        use_ros_path: also search ``ROS_PACKAGE_PATH`` and the installed packages.
    """

    folder: Path | None = None
    package_dirs: tuple[Path, ...] = ()
    use_ros_path: bool = True

    @classmethod
    def for_source(cls, source: str, package_dirs: Iterable[str | Path] = ()) -> MeshResolver:
        """The resolver of a robot loaded from ``source`` (a URDF path or ``bundled:NAME``)."""
        return cls(source_folder(source), tuple(Path(p) for p in package_dirs))

    def roots(self) -> tuple[Path, ...]:
        """Every folder a package is searched in, before the folders above the URDF."""
        return self.package_dirs + (ros_package_path() + installed_shares() if self.use_ros_path else ())

    def package(self, name: str) -> Path | None:
        """The folder of package ``name``, or None."""
        for root in self.roots():
            found = _search(root, name, _SEARCH_DEPTH)
            if found is not None:
                return found
        return None if self.folder is None else _above(self.folder, name)

    def resolve(self, filename: str) -> Path | None:
        """The existing file a URDF mesh ``filename`` names, or None."""
        if filename.startswith("file://"):
            path = Path(filename[len("file://"):])
            return path if path.is_file() else None
        if filename.startswith("package://"):
            name, _, rest = filename[len("package://"):].partition("/")
            root = self.package(name)
            path = None if root is None else root / rest
            return path if path is not None and path.is_file() else None
        path = Path(filename)
        if not path.is_absolute():
            if self.folder is None:
                return None
            path = self.folder / path
        return path if path.is_file() else None

    def why_not(self, filename: str) -> str:
        """Why :meth:`resolve` finds nothing for ``filename``, with the fix (one clause)."""
        if filename.startswith("package://"):
            name = filename[len("package://"):].partition("/")[0]
            where = [str(p) for p in self.roots()] + ([f"above {self.folder}"] if self.folder else [])
            if self.package(name) is None:
                return (f"package {name!r} not found (searched {', '.join(where) or 'nothing'}); pass "
                        f"--package-dir DIR (the folder holding {name}/) or set ROS_PACKAGE_PATH")
            return f"{filename}: no such file in package {name!r} ({self.package(name)})"
        return f"{filename}: no such file (relative paths start at {self.folder})"


def resolve_mesh(filename: str, folder: Path | None, package_dirs: Iterable[str | Path] = ()) -> Path | None:
    """The existing file a URDF mesh ``filename`` names, or None (see :class:`MeshResolver`).

    Args:
        filename: ``package://pkg/rel/path``, ``file:///abs/path``, an absolute or a relative path.
        folder: the folder of the URDF (relative paths and package lookup start there).
        package_dirs: folders given with ``--package-dir``.
    """
    return MeshResolver(folder, tuple(Path(p) for p in package_dirs)).resolve(filename)
