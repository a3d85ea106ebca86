"""What a report is built from: a folder of sysid outputs, found by content, not by name.

:func:`collect_run` reads every file it recognises in a folder:

* ``params.json`` (or any ``*.json`` with a params schema, ``sysid.params/2`` or older): the fit;
* ``*.json`` with schema ``sysid.trajectory/1`` and the CSV beside it: excitations, each
  matched to the recordings made from it by the CSV's sha256 (the recordings' metadata keeps it),
  never by its name or age;
* ``*.mcap`` datasets, told apart by their metadata: simulated or imported recordings
  (their role — training or validation — from the sha256 params.json records for its
  inputs), observer replays (``replay`` metadata, a ``tau_ext_est`` channel) and scenario
  logs (``source: scenario``, with the ``*.admittance.csv`` beside them);
* ``demo.json`` (the manifest of ``sysid demo``): settings, stage timings, environment.

So ``sysid report`` works on a demo folder and on any folder a user filled with the commands
by hand. Unreadable files become warnings, not errors.
"""

from __future__ import annotations

import json
import warnings as _warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sysid.errors import InputError, SysidError
from sysid.report.scenario_runs import ScenarioRun, load_scenario_run

__all__ = ["ExcitationFile", "RecordingFile", "RunInputs", "collect_run"]


@dataclass(frozen=True, eq=False)
class ExcitationFile:
    """A trajectory written by ``sysid excite``.

    Attributes:
        path: the CSV; meta: the ``traj.json`` content; trajectory: the samples
            (:class:`sysid.model.trajectory.Trajectory`); sha256: the CSV's digest.
    """

    path: Path
    meta: dict[str, Any]
    trajectory: Any
    sha256: str = ""

    @property
    def preset(self) -> str:
        """paper, optimized or random."""
        return str(self.meta.get("preset", self.path.stem))


@dataclass(frozen=True, eq=False)
class RecordingFile:
    """A dataset file and what it is.

    Attributes:
        path: the MCAP file; sha256: its digest; dataset: the :class:`sysid.dataset.Dataset`.
        role: ``train``, ``validation``, ``recording`` (neither), ``replay``.
    """

    path: Path
    sha256: str
    dataset: Any
    role: str


@dataclass(frozen=True, eq=False)
class RunInputs:
    """Everything found in a run folder.

    Attributes:
        folder: the folder.
        params_path, params: the fit (None when absent).
        excitations: by label (the preset, with the file's stem where two files share one), the
            trajectory of the training recordings first.
        recordings: training, validation and other recordings, in that order.
        replays: observer replays.
        scenarios: by key (:func:`sysid.report.scenario_runs.scenario_key`).
        manifest: ``demo.json`` content, or None.
        warnings: files that could not be used, and why.
    """

    folder: Path
    params_path: Path | None
    params: dict[str, Any] | None
    excitations: dict[str, ExcitationFile]
    recordings: tuple[RecordingFile, ...]
    replays: tuple[RecordingFile, ...]
    scenarios: dict[str, ScenarioRun]
    manifest: dict[str, Any] | None
    warnings: tuple[str, ...] = field(default=())

    def by_role(self, role: str) -> tuple[RecordingFile, ...]:
        """Recordings of one role (``train``, ``validation``, ``recording``)."""
        return tuple(r for r in self.recordings if r.role == role)

    def recorded_from(self, excitation: ExcitationFile) -> tuple[RecordingFile, ...]:
        """The recordings whose metadata names this trajectory's sha256."""
        return tuple(r for r in self.recordings if excitation.sha256 and _trajectory_digest(r) == excitation.sha256)


def _trajectory_digest(recording: RecordingFile) -> str | None:
    return ((recording.dataset.metadata or {}).get("trajectory") or {}).get("sha256")


def _labelled(found: list[ExcitationFile], recordings: list[RecordingFile]) -> dict[str, ExcitationFile]:
    """Excitations by label, those the recordings came from first (training before validation)."""
    rank = {}
    for k, rec in enumerate(recordings):
        rank.setdefault(_trajectory_digest(rec), k)
    found = sorted(found, key=lambda e: (rank.get(e.sha256, len(recordings)), e.path.name))
    presets = [e.preset for e in found]
    return {(e.preset if presets.count(e.preset) == 1 else f"{e.preset} ({e.path.stem})"): e for e in found}


def _read_json(path: Path) -> dict[str, Any] | None:
    try:
        content = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return None
    return content if isinstance(content, dict) else None


def _check_params(path: Path, content: dict[str, Any] | None) -> None:
    """Refuse a params file the report cannot read, in one line.

    Raises:
        InputError: not JSON, not a ``sysid.params`` object of a readable schema, or malformed content.
    """
    from sysid.regressor.identified import READABLE_SCHEMAS, IdentifiedModel

    if content is None:
        raise InputError(f"{path}: not readable as JSON; it is not the params.json sysid fit writes: fit again, or "
                         "move the file out of the folder")
    if content.get("schema") not in READABLE_SCHEMAS:
        raise InputError(f"{path}: schema {str(content.get('schema'))[:40]!r}, expected one of "
                         f"{', '.join(READABLE_SCHEMAS)}; fit again, or "
                         "move the file out of the folder")
    IdentifiedModel.from_dict(content, str(path))


def _roles(params: dict[str, Any] | None) -> dict[str, str]:
    """sha256 → role from params.json's inputs."""
    if not params:
        return {}
    fit = params.get("fit", {})
    out = {i["sha256"]: "validation" for i in fit.get("validation_inputs", []) if "sha256" in i}
    out.update({i["sha256"]: "train" for i in fit.get("inputs", []) if "sha256" in i})
    return out


def collect_run(folder: str | Path) -> RunInputs:
    """Read a run folder (see the module docstring).

    Raises:
        InputError: the folder does not exist or holds no sysid output at all.
    """
    from sysid.dataset import read_dataset
    from sysid.estimation import sha256_of
    from sysid.model.trajectory_csv import read_trajectory
    from sysid.regressor.identified import READABLE_SCHEMAS

    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"{folder}: no such folder; give the folder sysid demo (or your commands) wrote")
    notes: list[str] = []
    manifest = _read_json(folder / "demo.json") if (folder / "demo.json").is_file() else None
    params_path, params = None, None
    found: list[ExcitationFile] = []
    jsons = sorted(folder.glob("*.json"))
    preferred = [p for p in jsons if p.name == "params.json"] + [p for p in jsons if p.name != "params.json"]
    for path in preferred:
        content = _read_json(path)
        schema = (content or {}).get("schema")
        if path.name == "params.json" or schema in READABLE_SCHEMAS:
            _check_params(path, content)  # a corrupt fit is an error, never "nothing identified"
        if schema in READABLE_SCHEMAS and params is None:
            params_path, params = path, content
        elif schema == "sysid.trajectory/1":
            csv = path.with_suffix(".csv")
            try:
                found.append(ExcitationFile(csv, content, read_trajectory(csv), sha256_of(csv)))
            except SysidError as exc:
                notes.append(f"{csv.name}: trajectory not used ({exc})")
    roles = _roles(params)
    recordings: list[RecordingFile] = []
    replays: list[RecordingFile] = []
    scenarios: dict[str, ScenarioRun] = {}
    for path in sorted(folder.glob("*.mcap")):
        try:
            with _warnings.catch_warnings(record=True) as caught:
                _warnings.simplefilter("always")
                dataset = read_dataset(path)
            notes.extend(f"{path.name}: {w.message}" for w in caught)
        except SysidError as exc:
            notes.append(f"{path.name}: not read ({exc})")
            continue
        meta = dataset.metadata
        try:
            if meta.get("source") == "scenario":
                run = load_scenario_run(path, dataset)
                if run.key in scenarios:
                    notes.append(f"{path.name}: a second {run.key} run; the report uses {Path(scenarios[run.key].source).name}")
                else:
                    scenarios[run.key] = run
                continue
        except SysidError as exc:
            notes.append(f"{path.name}: scenario not used ({exc})")
            continue
        digest = sha256_of(path)
        if "replay" in meta and dataset.tau_ext_est is not None:
            replays.append(RecordingFile(path, digest, dataset, "replay"))
        else:
            recordings.append(RecordingFile(path, digest, dataset, roles.get(digest, "recording")))
    order = {"train": 0, "validation": 1, "recording": 2}
    recordings.sort(key=lambda r: (order[r.role], r.path.name))
    excitations = _labelled(found, recordings)
    if params is not None:
        found = {r.sha256 for r in recordings}
        for info in params["fit"].get("inputs", []) + params["fit"].get("validation_inputs", []):
            if info.get("sha256") not in found:
                notes.append(f"params.json input {Path(info.get('path', '?')).name} (sha256 "
                             f"{str(info.get('sha256'))[:12]}…) is not in {folder}; its figures are missing")
    if params is None and not recordings and not scenarios and not excitations:
        raise InputError(f"{folder}: holds no sysid output (params.json, traj.json, .mcap); run sysid demo -o {folder}")
    return RunInputs(folder, params_path, params, excitations, tuple(recordings), tuple(replays), scenarios,
                     manifest, tuple(notes))
