"""Export of an identified model (:class:`sysid.regressor.identified.IdentifiedModel`): params.json / YAML,
the identified URDF and MuJoCo MJCF."""

from __future__ import annotations

from sysid.atomic import atomic_write, atomic_write_text
from sysid.export.convert import FORMATS, export_params
from sysid.export.engine_model import EXPORT_MARGIN, EngineDynamics, LinkInertia, engine_dynamics, project_inertia
from sysid.export.mjcf_export import identified_mjcf, write_identified_mjcf
from sysid.export.mjcf_merge import merge_mjcf
from sysid.export.urdf_export import identified_urdf, write_identified_urdf

__all__ = [
    "EXPORT_MARGIN", "FORMATS", "EngineDynamics", "LinkInertia", "atomic_write",
    "atomic_write_text", "engine_dynamics", "export_params", "identified_mjcf", "identified_urdf",
    "merge_mjcf", "project_inertia", "write_identified_mjcf", "write_identified_urdf",
]
