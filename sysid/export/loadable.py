"""Writing an exported URDF or MJCF only once MuJoCo has loaded it, meshes included.

:func:`write_loadable` copies the meshes (``--copy-meshes``), writes the text to a temporary
file beside the output, loads that file in MuJoCo (and a URDF in pinocchio, collision meshes
included) and only then renames it into place. A model MuJoCo refuses is not written (one line
with MuJoCo's reason and the fix, exit 2) unless ``force``; then it is written and the summary
says it does not load.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

from sysid.errors import ModelError
from sysid.export.meshes import MeshPlacer
from sysid.model.engine_load import mujoco_load, pinocchio_load

__all__ = ["write_loadable"]


def write_loadable(path: str | Path, text: str, fmt: str, placer: MeshPlacer, force: bool = False) -> dict:
    """Write an export after loading it in MuJoCo (and pinocchio for a URDF); refuse missing meshes.

    Args:
        path: the output file.
        text: the URDF or MJCF text (mesh paths as ``placer`` placed them).
        fmt: ``"urdf"`` or ``"mjcf"``.
        placer: the export's meshes (copied first with ``--copy-meshes``).
        force: write a model MuJoCo refuses (said in the summary) instead of refusing it.

    Returns:
        ``loads``: one entry per engine (:meth:`sysid.model.engine_load.EngineLoad.to_dict`),
        ``loads_in_mujoco``, and the placer's summary (meshes dropped and copied).

    Raises:
        ModelError: a mesh of the source was not found, or MuJoCo does not load the export, and
            ``force`` is False (nothing written, meshes copied for it removed).
    """
    from sysid.atomic import write_temporary

    path = Path(path)
    if placer.missing and not force:
        what, uri, why = placer.missing[0]
        raise ModelError(f"{path}: {len(placer.missing)} mesh(es) of the source URDF not found, first {what} {uri} "
                         f"({why}); nothing written; --force writes the export without them")
    folder_existed = placer.mesh_folder.exists()
    copied = placer.copy_files()
    temporary = write_temporary(path, text)
    try:
        loads = [mujoco_load(temporary)] + ([pinocchio_load(temporary)] if fmt == "urdf" else [])
        refused = [load for load in loads if not load.ok]
        if refused and not force:
            first = refused[0]
            for target in copied:
                with contextlib.suppress(OSError):
                    target.unlink()
            if copied and not folder_existed:
                with contextlib.suppress(OSError):
                    placer.mesh_folder.rmdir()
            raise ModelError(f"{path}: the exported {fmt.upper()} does not load in {first.engine}: "
                             f"{first.error.replace(str(temporary), str(path))}; nothing written; fix the source "
                             "URDF's geometry (MuJoCo reads STL, OBJ and MSH meshes), or pass --force to write it "
                             "anyway")
        os.replace(temporary, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(temporary)
        raise
    entries = []
    for load in loads:
        entry = load.to_dict()
        entry["path"] = str(path)
        entries.append(entry)
    return {"loads": entries, "loads_in_mujoco": loads[0].ok, **placer.summary()}
