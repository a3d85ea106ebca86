"""Export of identified parameters: params.json / YAML and the identified URDF."""

from __future__ import annotations

from sysid.atomic import atomic_write, atomic_write_text
from sysid.export.convert import export_params
from sysid.export.params import SCHEMA, IdentifiedParameters, load_params, params_dict, write_params
from sysid.export.urdf_export import identified_urdf, write_identified_urdf

__all__ = [
    "SCHEMA", "IdentifiedParameters", "atomic_write", "atomic_write_text", "export_params", "identified_urdf", "load_params",
    "params_dict", "write_identified_urdf", "write_params",
]
