"""What ``sysid export`` runs: params.json to JSON, YAML, an identified URDF or MJCF."""

from __future__ import annotations

import warnings
from pathlib import Path

from sysid.errors import InputError
from sysid.regressor.identified import IdentifiedModel
from sysid.regressor.friction import FRICTION_TERMS

__all__ = ["export_params", "FORMATS"]

#: The formats ``sysid export`` writes.
FORMATS: tuple[str, ...] = ("json", "yaml", "urdf", "mjcf")


def export_params(params_path: IdentifiedModel | str | Path, fmt: str, output: str | Path, allow_inconsistent: bool = False,
                  merge: str | Path | None = None, *, copy_meshes: bool = False,
                  package_dirs: tuple[str | Path, ...] = (), force: bool = False) -> dict:
    """Convert a params file.

    Args:
        params_path: params.json (or .yaml) from ``sysid fit``, or the identified model in memory.
        fmt: ``json``, ``yaml``, ``urdf`` or ``mjcf``.
        output: the file to write (atomically).
        allow_inconsistent: URDF/MJCF: write links that are not physically consistent (and
            negative friction) as identified, with a warning, instead of refusing.
        merge: MJCF only: a user's MJCF whose geometry is kept and whose dynamics are replaced.
        copy_meshes: URDF/MJCF: copy the meshes into ``<output stem>_meshes/`` beside the output
            and name them relatively (default: absolute paths of the files found).
        package_dirs: folders holding the packages ``package://`` mesh URIs name (``--package-dir``).
        force: URDF/MJCF: write the export even when MuJoCo (or pinocchio) does not load it
            (``allow_inconsistent`` implies it: non-physical links are written on request, and
            MuJoCo refuses them; the summary says so).

    Returns:
        A summary: output, format, robot, joints, and for URDF/MJCF what was projected,
        refused or cannot be expressed.

    Raises:
        InputError: unknown format, ``merge`` with a format other than mjcf, a link that is not
            physical (without ``allow_inconsistent``).
    """
    if fmt not in FORMATS:
        raise InputError(f"--format {fmt!r}: choose one of {', '.join(FORMATS)}")
    if merge is not None and fmt != "mjcf":
        raise InputError(f"--merge {merge}: merging works with --format mjcf only")
    params = params_path if isinstance(params_path, IdentifiedModel) else IdentifiedModel.load(params_path)
    summary = {"output": str(output), "format": fmt, "robot": params.robot_name, "joints": list(params.joints)}
    if fmt in ("json", "yaml"):
        params.save(output, fmt)
        return summary
    robot = params.robot_spec()
    from sysid.export.meshes import MeshPlacer, MeshResolver

    placer = MeshPlacer(MeshResolver.for_source(params.robot_source or "", package_dirs), Path(output), copy_meshes)
    force = force or allow_inconsistent
    if fmt == "urdf":
        from sysid.export.urdf_export import write_identified_urdf

        dynamics, loads = write_identified_urdf(robot, params, output, allow_inconsistent, placer, force)
        details = {**dynamics.summary(), **loads, "warnings": list(dynamics.warnings),
                   "not_in_urdf": [t.label for t in FRICTION_TERMS if t.urdf is None or t.urdf[1] != 1.0]
                   + ["Coulomb tanh smoothing"]}
    elif merge is not None:
        from sysid.export.mjcf_merge import merge_mjcf

        details = merge_mjcf(robot, params, merge, output, allow_inconsistent)
    else:
        from sysid.export.mjcf_export import write_identified_mjcf

        details = write_identified_mjcf(robot, params, output, allow_inconsistent, placer, force)
    for message in details["warnings"]:
        warnings.warn(message, stacklevel=2)
    return {**summary, **details}
