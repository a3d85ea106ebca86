"""Finding the mesh files a URDF names (``package://`` URIs and relative paths).

MuJoCo does not resolve ``package://pkg/...``; ROS does, from its package path. A URDF that
sysid writes names each mesh by an absolute path where the file can be found: the package
is looked up as a folder of that name (or holding a ``package.xml`` naming it) in the folders
above the source URDF.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

__all__ = ["resolve_mesh", "source_folder", "MUJOCO_MESH_SUFFIXES"]

#: Mesh formats MuJoCo reads (others, e.g. COLLADA .dae, it refuses).
MUJOCO_MESH_SUFFIXES: tuple[str, ...] = (".stl", ".obj", ".msh")


def source_folder(source: str) -> Path | None:
    """The folder of the URDF a robot came from (None for bundled or generated robots)."""
    if not source or source.startswith("bundled:") or source.startswith("<"):
        return None
    path = Path(source)
    return path.parent if path.is_file() else None


def _package_root(name: str, start: Path) -> Path | None:
    for folder in (start, *start.parents):
        if folder.name == name:
            return folder
        candidate = folder / name
        if candidate.is_dir():
            return candidate
        manifest = folder / "package.xml"
        if manifest.is_file():
            try:
                if ET.parse(manifest).getroot().findtext("name", "").strip() == name:
                    return folder
            except ET.ParseError:
                pass
    return None


def resolve_mesh(filename: str, folder: Path | None) -> Path | None:
    """The existing file a URDF mesh ``filename`` names, or None.

    Args:
        filename: ``package://pkg/rel/path``, ``file:///abs/path``, an absolute or a relative path.
        folder: the folder of the URDF (relative paths and package lookup start there).
    """
    if filename.startswith("file://"):
        path = Path(filename[len("file://"):])
        return path if path.is_file() else None
    if filename.startswith("package://"):
        if folder is None:
            return None
        package, _, rest = filename[len("package://"):].partition("/")
        root = _package_root(package, folder)
        path = None if root is None else root / rest
        return path if path is not None and path.is_file() else None
    path = Path(filename)
    if not path.is_absolute():
        if folder is None:
            return None
        path = folder / path
    return path if path.is_file() else None
