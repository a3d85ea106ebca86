"""Mesh files of an exported URDF or MJCF: found as :mod:`sysid.model.meshes` finds them."""

from __future__ import annotations

from sysid.model.meshes import MUJOCO_MESH_SUFFIXES, MeshResolver, resolve_mesh, source_folder

__all__ = ["MUJOCO_MESH_SUFFIXES", "MeshResolver", "resolve_mesh", "source_folder"]
