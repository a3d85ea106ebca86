"""Checks and small inputs shared by the mesh-collision and export tests, and by the foreign-arms tier.

* :func:`assert_mesh_clearance_finite` — what ``sysid excite ARM.urdf --json`` must say of a
  meshed arm: a finite minimum clearance computed on its meshes, nothing unchecked, never "ok"
  below the threshold asked for.
* :func:`assert_exports_load` — an exported URDF or MJCF loads in MuJoCo (and a URDF in
  pinocchio) with every collision mesh of the source.
* :func:`cube_obj`, :func:`mesh_urdf` — a unit cube mesh and a two-link URDF using it.
"""

from __future__ import annotations

import math
from pathlib import Path

__all__ = ["assert_exports_load", "assert_mesh_clearance_finite", "cube_obj", "mesh_urdf"]


def assert_mesh_clearance_finite(excite_json: dict, mesh_elements: int | None = None) -> None:
    """The clearance figures of ``sysid excite --json`` for an arm whose collision elements are meshes.

    Args:
        excite_json: the parsed stdout of ``sysid excite ... --json``.
        mesh_elements: the number of ``<collision>`` meshes of the URDF (None: at least one).
    """
    d = excite_json
    hulls = d["clearance_mesh_hulls"]
    assert hulls >= 1 if mesh_elements is None else hulls == mesh_elements, (hulls, mesh_elements)
    assert d["clearance_unchecked"] == 0, d["clearance_unchecked_elements"]
    assert d["clearance_pairs"] > 0, "no pair checked"
    assert d["min_clearance_m"] is not None and math.isfinite(d["min_clearance_m"]), d["min_clearance_m"]
    assert "NOT checked" not in d["clearance_source"]
    threshold = d["clearance_threshold_m"]
    if d["clearance_ok"]:  # one rule for ok: never below the threshold asked for
        assert d["clearance_status"] == "ok" and d["min_clearance_m"] >= threshold, d
    else:
        assert d["clearance_status"] in ("missed", "collision") and d["min_clearance_m"] < threshold, d


def assert_exports_load(paths: list[Path], source_collision_meshes: int) -> None:
    """Every exported URDF/MJCF in ``paths`` loads in MuJoCo with the source's collision meshes.

    Args:
        paths: exported ``.urdf`` and ``.xml`` files (where ``sysid export`` wrote them).
        source_collision_meshes: the number of ``<collision>`` meshes of the source URDF.
    """
    import mujoco
    import pinocchio as pin

    for path in paths:
        model = mujoco.MjModel.from_xml_path(str(path))  # raises when a mesh file is not found
        assert model.nmesh >= source_collision_meshes, (path, model.nmesh)
        if path.suffix == ".urdf":
            robot = pin.buildModelFromUrdf(str(path))
            geometry = pin.buildGeomFromUrdf(robot, str(path), pin.GeometryType.COLLISION,
                                             package_dirs=[str(path.parent)])
            meshes = sum(1 for o in geometry.geometryObjects if o.meshPath)
            assert meshes >= source_collision_meshes, (path, meshes)


def cube_obj(path: Path) -> Path:
    """A unit cube centred at the origin as a Wavefront OBJ (8 vertices, 6 quads)."""
    corners = [(x, y, z) for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)]
    faces = [(1, 2, 4, 3), (5, 7, 8, 6), (1, 5, 6, 2), (3, 4, 8, 7), (1, 3, 7, 5), (2, 6, 8, 4)]
    path.write_text("".join(f"v {x} {y} {z}\n" for x, y, z in corners)
                    + "".join("f " + " ".join(map(str, f)) + "\n" for f in faces))
    return path


def mesh_urdf(path: Path, filename: str, scale: float = 0.06) -> Path:
    """A base and two links (revolute about y); link l2 has the mesh ``filename`` (scaled) 0.15 m up."""
    inertial = ('<inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/>'
                "</inertial>")
    path.write_text(
        f'<robot name="meshy"><link name="base"><collision><geometry><box size="0.1 0.1 0.1"/></geometry>'
        f'</collision></link><joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>'
        f'<origin xyz="0 0 0.1"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>'
        f'<link name="l1">{inertial}</link><joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>'
        f'<origin xyz="0 0 0.2"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>'
        f'<link name="l2">{inertial}<collision><origin xyz="0 0 0.15"/><geometry><mesh filename="{filename}" '
        f'scale="{scale} {scale} {scale}"/></geometry></collision></link></robot>')
    return path
