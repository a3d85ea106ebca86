"""Mesh paths of vendor URDFs resolved for MuJoCo (sysid.export.meshes)."""

from __future__ import annotations

from sysid.export.meshes import resolve_mesh, source_folder

from tests.export.engines import ERD_ARMS, erd_robots


def test_package_uris_resolve_next_to_the_source(tmp_path):
    urdf = erd_robots() / ERD_ARMS["panda"]
    folder = source_folder(str(urdf))
    found = resolve_mesh("package://example-robot-data/robots/panda_description/meshes/collision/link0.stl", folder)
    assert found is not None and found.is_file() and found.name == "link0.stl"
    assert resolve_mesh("package://no_such_package/x.stl", folder) is None
    (tmp_path / "m.stl").write_text("solid x\nendsolid x\n")
    assert resolve_mesh("m.stl", tmp_path) == tmp_path / "m.stl"
    assert resolve_mesh(f"file://{tmp_path / 'm.stl'}", None) == tmp_path / "m.stl"
    assert source_folder("bundled:ever6") is None and resolve_mesh("m.stl", None) is None
