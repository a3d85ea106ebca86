"""Mesh files of an exported URDF or MJCF: found, rewritten so the export loads from where it is written, or copied.

The source URDF's mesh references (``package://``, relative paths, ``file://``) are found as
:class:`sysid.model.meshes.MeshResolver` finds them (``--package-dir``, ``ROS_PACKAGE_PATH``,
installed packages, the URDF's folder). In the export each becomes:

* the absolute path of the file found (the default): the export loads on this machine from
  wherever it is written;
* with ``--copy-meshes``, a path relative to the export, the file copied into the folder
  ``<export stem>_meshes/`` beside it: export and folder can be moved together;
* a mesh that cannot be found is dropped (its ``<collision>`` or ``<visual>`` element, or the
  MJCF geom) and listed in :attr:`MeshPlacer.missing`: the export is then refused
  (:mod:`sysid.export.loadable`) unless forced; a mesh in a format MuJoCo does not read (a
  COLLADA visual) is left out of an MJCF and listed in :attr:`MeshPlacer.unreadable`.
  :meth:`MeshPlacer.dropped_lines` groups both by reason, one line each, for stdout.
"""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass, field
from pathlib import Path

from sysid.errors import OutputPathError
from sysid.model.meshes import MUJOCO_MESH_SUFFIXES, MeshResolver, resolve_mesh, source_folder

__all__ = ["MUJOCO_MESH_SUFFIXES", "MeshPlacer", "MeshResolver", "resolve_mesh", "source_folder"]


@dataclass
class MeshPlacer:
    """Where an export's meshes go (one per export; collects copies and drops as it goes).

    Attributes:
        resolver: finds the source URDF's meshes.
        output: the export's path.
        copy: copy the meshes beside the export (``--copy-meshes``) instead of naming them absolutely.
        copies: source file -> path relative to the export's folder, of every mesh to copy.
        missing: (what, URI, why) of every mesh not found.
        unreadable: (what, URI, why) of every mesh left out of an MJCF for its format.
    """

    resolver: MeshResolver
    output: Path
    copy: bool = False
    copies: dict[Path, str] = field(default_factory=dict)
    missing: list[tuple[str, str, str]] = field(default_factory=list)
    unreadable: list[tuple[str, str, str]] = field(default_factory=list)

    @property
    def dropped(self) -> list[str]:
        """One line per mesh left out: ``"<what> mesh <URI>: <why>"``."""
        return [f"{what} mesh {uri}: {why}" for what, uri, why in self.missing + self.unreadable]

    def dropped_lines(self) -> list[str]:
        """The meshes left out, grouped by reason: one line per reason naming the elements."""
        groups: dict[str, list[str]] = {}
        for what, _, why in self.missing + self.unreadable:
            groups.setdefault(why, []).append(what)
        return [f"{len(items)} mesh(es) left out ({', '.join(items)}): {why}" for why, items in groups.items()]

    @property
    def mesh_folder(self) -> Path:
        """The folder ``--copy-meshes`` fills: ``<export stem>_meshes`` beside the export."""
        return self.output.with_name(f"{self.output.stem}_meshes")

    def place(self, filename: str, what: str, mujoco_only: bool = False) -> str | None:
        """The file name to write for a source mesh reference, or None (dropped, recorded in :attr:`dropped`).

        Args:
            filename: the source URDF's ``filename`` attribute.
            what: what it belongs to, for the dropped line (e.g. ``"wrist_1_link collision"``).
            mujoco_only: the export is read by MuJoCo only (MJCF): a format MuJoCo does not read is dropped.
        """
        path = self.resolver.resolve(filename)
        if path is None:
            self.missing.append((what, filename, self.resolver.why_not(filename)))
            return None
        if mujoco_only and path.suffix.lower() not in MUJOCO_MESH_SUFFIXES:
            self.unreadable.append((what, filename, f"MuJoCo reads {', '.join(MUJOCO_MESH_SUFFIXES)} only, not "
                                                    f"{path.suffix}"))
            return None
        path = path.resolve()
        if not self.copy:
            return str(path)
        if path not in self.copies:
            taken = set(self.copies.values())
            name, k = path.name, 1
            while f"{self.mesh_folder.name}/{name}" in taken:
                k += 1
                name = f"{path.stem}_{k}{path.suffix}"
            self.copies[path] = f"{self.mesh_folder.name}/{name}"
        return self.copies[path]

    def copy_files(self) -> list[Path]:
        """Copy every mesh :meth:`place` kept into :attr:`mesh_folder` (each via a temporary file and a rename).

        Returns:
            The files written.

        Raises:
            OutputPathError: the folder cannot be created or a file cannot be written.
        """
        if not self.copies:
            return []
        written = []
        try:
            self.mesh_folder.mkdir(exist_ok=True)
            for source, relative in self.copies.items():
                target = self.output.parent / relative
                temporary = target.with_name(f".{target.name}.tmp{os.getpid()}")
                shutil.copyfile(source, temporary)
                os.replace(temporary, target)
                written.append(target)
        except OSError as exc:
            raise OutputPathError(f"--copy-meshes: cannot write {self.mesh_folder} ({exc.strerror or exc}); "
                                  "choose another -o folder") from None
        return written

    def summary(self) -> dict:
        """JSON-friendly: the meshes dropped and copied."""
        return {"dropped_meshes": list(self.dropped), "dropped_lines": self.dropped_lines(),
                "missing_meshes": len(self.missing),
                "copied_meshes": sorted(self.copies.values()) if self.copy else [],
                "mesh_folder": str(self.mesh_folder) if self.copy and self.copies else None}
