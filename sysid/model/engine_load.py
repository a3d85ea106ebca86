"""Does a URDF or MJCF file load in MuJoCo, meshes included? And what was in it.

:func:`mujoco_load` compiles the file with ``mujoco.MjModel.from_xml_path`` (which opens every
mesh file it names, relative paths from the file's folder) and reports the bodies, joints,
geoms and meshes it holds, or the one-line reason MuJoCo gives for refusing it.
:func:`pinocchio_load` builds the model and its collision geometry (meshes loaded by coal).
Export (``sysid export``) and ``sysid check`` both ask these, so what they say was checked
was really loaded.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["EngineLoad", "load_everywhere", "mujoco_load", "pinocchio_load"]


@dataclass(frozen=True)
class EngineLoad:
    """The outcome of loading a model file in one engine.

    Attributes:
        engine: ``"mujoco 3.x.y"`` or ``"pinocchio 3.x"``.
        path: the file loaded.
        ok: it loaded.
        error: MuJoCo's or pinocchio's reason, one line ("" when it loaded).
        counts: what it holds (bodies, joints, geoms, meshes; for pinocchio joints and collision objects).
        mesh_files: the mesh files it opened.
        skipped: why the file was not loaded in this engine at all (not ok, and not a refusal
            either: said as not checked), "" when it was.
    """

    engine: str
    path: str
    ok: bool
    error: str = ""
    counts: dict[str, int] = field(default_factory=dict)
    mesh_files: tuple[str, ...] = ()
    skipped: str = ""

    def line(self) -> str:
        """One line: what loaded, with its counts, or why not."""
        if self.skipped:
            return f"NOT loaded in {self.engine}: {self.skipped}"
        if not self.ok:
            return f"{self.path} does not load in {self.engine}: {self.error}"
        what = ", ".join(f"{v} {k}" for k, v in self.counts.items())
        return f"loads in {self.engine}: {what}"

    def to_dict(self) -> dict:
        """JSON-friendly."""
        return {"engine": self.engine, "ok": self.ok, "error": self.error or None, "counts": dict(self.counts),
                "mesh_files": list(self.mesh_files),
                "skipped": self.skipped or None}


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return (text[0] if text else type(exc).__name__)[:300]


def _mesh_files(path: Path) -> tuple[str, ...]:
    """Mesh file names an MJCF ``<mesh file>`` or URDF ``<mesh filename>`` gives (as written)."""
    from sysid.errors import SysidError
    from sysid.model.xml_text import parse_xml, read_xml_text

    try:  # entities refused, size bounded (the file was checked already; this stays safe alone)
        root = parse_xml(read_xml_text(path, "model file"), str(path))
    except (SysidError, OSError):
        return ()
    names = [m.get("file") or m.get("filename") or "" for m in root.iter("mesh")]
    return tuple(n for n in names if n)


def mujoco_load(path: str | Path) -> EngineLoad:
    """Load a URDF or MJCF in MuJoCo (never raises for a model MuJoCo refuses)."""
    import mujoco

    path = Path(path).resolve()
    engine = f"mujoco {mujoco.__version__}"
    try:
        model = mujoco.MjModel.from_xml_path(str(path))
    except Exception as exc:  # MuJoCo raises ValueError (and others) with its compiler message
        return EngineLoad(engine, str(path), False, _first_line(exc))
    counts = {"bodies": int(model.nbody) - 1, "joints": int(model.njnt), "geoms": int(model.ngeom),
              "meshes": int(model.nmesh)}
    return EngineLoad(engine, str(path), True, "", counts, _mesh_files(path))


def pinocchio_load(path: str | Path, package_dirs: tuple[str | Path, ...] = ()) -> EngineLoad:
    """Build a URDF's pinocchio model and its collision geometry, meshes included (never raises).

    Mesh file names are absolute, relative to the URDF's folder (as ``sysid export`` writes them),
    or ``package://`` URIs found under one of ``package_dirs``.
    """
    import pinocchio as pin

    path = Path(path).resolve()
    engine = f"pinocchio {pin.__version__}"
    try:
        model = pin.buildModelFromUrdf(str(path))
        geometry = pin.buildGeomFromUrdf(model, str(path), pin.GeometryType.COLLISION,
                                         package_dirs=[str(path.parent), *(str(d) for d in package_dirs)])
    except Exception as exc:  # pinocchio raises ValueError/RuntimeError with the parser's message
        return EngineLoad(engine, str(path), False, _first_line(exc))
    counts = {"joints": int(model.njoints) - 1, "collision objects": int(geometry.ngeoms)}
    return EngineLoad(engine, str(path), True, "", counts, _mesh_files(path))


def load_everywhere(model: str | Path, fmt: str) -> list[EngineLoad]:
    """Every engine load :command:`sysid check` runs on a file: MuJoCo, and pinocchio for a URDF.

    Args:
        model: the file (a bundled robot name is not a file: nothing is loaded, empty list).
        fmt: the format :func:`sysid.model.physical.check_model` found (``"urdf"`` or ``"mjcf"``).
    """
    path = Path(model)
    if not path.is_file():
        return []
    if fmt.lower() != "urdf":
        return [mujoco_load(path)]
    from sysid.model.meshes import MeshResolver

    roots = MeshResolver.for_source(str(path)).roots()  # package:// as sysid's collision check finds them
    packaged = [m for m in _mesh_files(path) if m.startswith("package://")]
    if packaged:  # MuJoCo resolves no package:// URI: loading the file as written says nothing of its meshes
        import mujoco

        mj = EngineLoad(f"mujoco {mujoco.__version__}", str(path.resolve()), False,
                        skipped=f"{len(packaged)} mesh(es) are package:// URIs, which MuJoCo does not resolve; "
                                "sysid export writes a copy with their paths resolved, which it loads")
    else:
        mj = mujoco_load(path)
    return [mj, pinocchio_load(path, roots)]
