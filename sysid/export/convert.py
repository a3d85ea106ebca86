"""What ``sysid export`` runs: params.json to JSON, YAML or an identified URDF."""

from __future__ import annotations

from pathlib import Path

from sysid.errors import InputError
from sysid.export.params import load_params, write_params
from sysid.export.urdf_export import write_identified_urdf

__all__ = ["export_params"]


def export_params(params_path: str | Path, fmt: str, output: str | Path) -> dict:
    """Convert a params file.

    Args:
        params_path: params.json (or .yaml) from ``sysid fit``.
        fmt: ``json``, ``yaml`` or ``urdf``.
        output: the file to write (atomically).

    Returns:
        A summary: output, format, robot, joints.
    """
    params = load_params(params_path)
    if fmt in ("json", "yaml"):
        write_params(params.content, output, fmt)
    elif fmt == "urdf":
        write_identified_urdf(params.robot(), params, output)
    else:
        raise InputError(f"--format {fmt!r}: choose json, yaml or urdf")
    return {"output": str(output), "format": fmt, "robot": params.content["robot"], "joints": list(params.joints)}
