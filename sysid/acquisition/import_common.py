"""What the CSV and ROS 2 bag importers share: joint matching, units, eq. 6, the metadata record.

Joint names in a log are matched to the model exactly, after an optional explicit renaming
(``--map LOG_NAME=MODEL_NAME``). Every identified joint of the robot must be in the log (else
an error lists the missing ones); log joints that are movable but not identified are ignored
with a note; log joints the model does not have are ignored with a note, or are an error with
``strict``.

Torque and current (DESIGN.md eq. 6): when the log carries motor current I, the dataset keeps
it raw in ``current`` [A] and ``tau = N·K·I`` [N·m] from the motor spec; when it carries joint
torque τ instead, ``tau = τ`` and ``current = τ / (N·K)``, so both channels exist. The metadata
says which one was measured.

The metadata record of an imported dataset (DESIGN.md "Dataset"; keys in SI)::

    source: "import"     backend: "sysid.acquisition.import_csv" | "...import_bag"
    sysid_version, robot, robot_source, joints, locked_joints_rad, motors (as for sim runs)
    rate_hz, sample_time_s, seed: null, noise: null
    measured: "current" | "torque"     tau: how tau and current were obtained (eq. 6)
    original: {file, path, format, sha256, size_bytes[, files]}
    import: {format-specific mapping and units, joint matching, cleaning: {counts ...}}
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from sysid.acquisition.metadata import metadata_header
from sysid.acquisition.resample import CleanOptions, Resampled
from sysid.dataset import Dataset
from sysid.errors import FileFormatError, JointMismatchError, OutputPathError
from sysid.model.drives import current_from_torque, torque_from_current
from sysid.model.robot import RobotSpec

__all__ = [
    "CURRENT_SCALE",
    "ImportOptions",
    "ImportResult",
    "JointMatch",
    "Measured",
    "build_dataset",
    "check_output",
    "match_joints",
    "parse_joint_map",
    "source_digest",
]

Measured = Literal["current", "torque"]
CURRENT_SCALE: dict[str, float] = {"A": 1.0, "mA": 1e-3}
"""Factor from a current unit to A."""


def parse_joint_map(items: Iterable[str] | None) -> dict[str, str]:
    """``["shoulder=l_joint1", ...]`` -> ``{"shoulder": "l_joint1"}`` (log name -> model name).

    Raises:
        JointMismatchError: an item is not ``LOG_NAME=MODEL_NAME`` or a log name is mapped twice.
    """
    out: dict[str, str] = {}
    for item in items or ():
        log_name, sep, model_name = (part.strip() for part in item.partition("="))
        if not sep or not log_name or not model_name:
            raise JointMismatchError(f"--map {item!r}: expected LOG_NAME=MODEL_NAME, e.g. --map shoulder_pan=joint1")
        if log_name in out:
            raise JointMismatchError(f"--map: {log_name!r} is mapped twice ({out[log_name]!r}, {model_name!r}); map it once")
        out[log_name] = model_name
    return out


@dataclass(frozen=True)
class ImportOptions:
    """Options every importer takes.

    Attributes:
        joint_map: log joint name -> model joint name (explicit renaming, applied first).
        strict: fail on log joints the model does not have instead of ignoring them.
        clean: cleaning and resampling options.
    """

    joint_map: Mapping[str, str] = field(default_factory=dict)
    strict: bool = False
    clean: CleanOptions = field(default_factory=CleanOptions)

    def __post_init__(self) -> None:
        object.__setattr__(self, "joint_map", dict(self.joint_map))
        targets = list(self.joint_map.values())
        dup = sorted({x for x in targets if targets.count(x) > 1})
        if dup:
            raise JointMismatchError(f"--map: model joint(s) {dup} are the target of several log names; map one to each")


@dataclass(frozen=True)
class JointMatch:
    """How the joints of a log map onto the robot's identified joints.

    Attributes:
        log_names: the log's joint names, one per identified joint in ``robot.joints`` order.
        ignored_unknown: log joints the model does not have (ignored).
        ignored_locked: log joints the model has but does not identify (ignored).
        renamed: the renamings applied, log name -> model name.
    """

    log_names: tuple[str, ...]
    ignored_unknown: tuple[str, ...]
    ignored_locked: tuple[str, ...]
    renamed: dict[str, str]

    def notes(self) -> list[str]:
        """One remark per kind of ignored joint."""
        out = []
        if self.ignored_unknown:
            out.append(f"ignored log joint(s) {list(self.ignored_unknown)} that the model does not have "
                       "(map them with --map, or --strict to fail)")
        if self.ignored_locked:
            out.append(f"ignored log joint(s) {list(self.ignored_locked)} that the model does not identify "
                       "(select them with --joints)")
        return out

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready record for the metadata."""
        return {"log_names": list(self.log_names), "renamed": dict(self.renamed),
                "ignored_unknown": list(self.ignored_unknown), "ignored_not_identified": list(self.ignored_locked)}


def match_joints(log_names: Sequence[str], robot: RobotSpec, options: ImportOptions, where: str) -> JointMatch:
    """Match a log's joint names to the robot's identified joints.

    Args:
        log_names: joint names as the log spells them (unique).
        robot: the robot; ``robot.joints`` are required, ``robot.movable`` are known.
        options: the renaming and ``strict``.
        where: the file or topic, for messages.

    Returns:
        The match.

    Raises:
        JointMismatchError: identified joints missing from the log, unknown log joints with
            ``strict``, a ``--map`` source not in the log or target not in the model, or two
            log joints landing on one model joint.
    """
    log_names = tuple(log_names)
    unknown_src = sorted(set(options.joint_map) - set(log_names))
    if unknown_src:
        raise JointMismatchError(f"{where}: --map names {unknown_src}, which the log does not have; "
                                 f"its joints are {list(log_names)}")
    bad_target = sorted(set(options.joint_map.values()) - set(robot.movable))
    if bad_target:
        raise JointMismatchError(f"{where}: --map targets {bad_target}, which robot {robot.name!r} does not have; "
                                 f"its joints are {list(robot.movable)}")
    model_of = {name: options.joint_map.get(name, name) for name in log_names}
    landed: dict[str, list[str]] = {}
    for log_name, model_name in model_of.items():
        landed.setdefault(model_name, []).append(log_name)
    clash = {m: v for m, v in landed.items() if len(v) > 1 and m in robot.movable}
    if clash:
        raise JointMismatchError(f"{where}: several log joints land on one model joint {clash}; fix --map")
    unknown = tuple(n for n in log_names if model_of[n] not in robot.movable)
    if unknown and options.strict:
        raise JointMismatchError(
            f"{where}: the log has joint(s) {list(unknown)} that robot {robot.name!r} does not have "
            f"(--strict); map them with --map LOG_NAME=MODEL_NAME or drop --strict to ignore them"
        )
    missing = [j for j in robot.joints if j not in landed]
    if missing:
        raise JointMismatchError(
            f"{where}: the log lacks joint(s) {missing} that robot {robot.name!r} identifies; the log has "
            f"{list(log_names)}; rename with --map LOG_NAME=MODEL_NAME or choose joints with --joints"
        )
    locked = tuple(n for n in log_names if model_of[n] in robot.movable and model_of[n] not in robot.joints)
    renamed = {k: v for k, v in options.joint_map.items() if k != v}
    return JointMatch(tuple(landed[j][0] for j in robot.joints), unknown, locked, renamed)


def source_digest(path: Path, files: Sequence[Path] | None = None) -> dict[str, Any]:
    """Name, absolute path, size and sha256 of the input (a bag directory hashes its files in order).

    Args:
        path: the file or bag directory given.
        files: for a directory, the files that make it up, in reading order.
    """
    members = list(files) if path.is_dir() and files else [path]
    total = hashlib.sha256()
    per_file = []
    size = 0
    for member in members:
        digest = hashlib.sha256()
        with open(member, "rb") as stream:
            for block in iter(lambda: stream.read(1 << 20), b""):
                digest.update(block)
        size += member.stat().st_size
        per_file.append({"file": member.name, "sha256": digest.hexdigest()})
        total.update(f"{member.name}\0{digest.hexdigest()}\n".encode())
    out: dict[str, Any] = {"file": path.name, "path": str(path.resolve()), "size_bytes": size}
    if path.is_dir():
        out["sha256"] = total.hexdigest()
        out["sha256_of"] = "lines 'NAME\\0SHA256\\n' of the files, in order"
        out["files"] = per_file
    else:
        out["sha256"] = per_file[0]["sha256"]
    return out


@dataclass(frozen=True)
class ImportResult:
    """An imported log.

    Attributes:
        dataset: the dataset (t from 0 on a uniform grid, SI, ``robot.joints`` order).
        notes: remarks for the user (ignored joints, derived velocity, ...), one line each.
        summary: one line: rows read, samples out, rate, repeats dropped, largest step,
            resampled fraction.
        output: the file written, or None.
    """

    dataset: Dataset
    notes: tuple[str, ...]
    summary: str
    output: Path | None = None

    def as_dict(self) -> dict[str, Any]:
        """JSON summary: output, dataset summary, the import record and the notes."""
        return {"output": str(self.output) if self.output else None, **self.dataset.summary(),
                "measured": self.dataset.metadata.get("measured"), "import": self.dataset.metadata.get("import"),
                "notes": list(self.notes)}


def _summary_line(name: str, resampled: Resampled) -> str:
    rep = resampled.report
    rows, main = rep["rows_read"], rep["streams"][0]
    word = "rows" if main["row_word"] == "line" else f"{main['row_word']}s"
    more = f" (+{rows - main['rows_read']} on the current topic)" if len(rep["streams"]) > 1 else ""
    parts = [f"imported {name}: {main['rows_read']} {word}{more} -> {rep['samples_out']} samples at "
             f"{rep['rate_hz']:.6g} Hz ({rep['duration_s']:.3f} s)",
             f"dropped {rep['repeats_dropped']} exact repeats ({100.0 * rep['repeats_dropped'] / rows:.1f} %) and "
             f"{rep['stale_rows_dropped']} stale rows ({100.0 * rep['stale_rows_dropped'] / rows:.1f} %)",
             f"largest step {1e3 * rep['largest_step_s']:.3g} ms ({rep['gaps']} gaps > 1.5 steps)",
             f"resampled {100.0 * rep['resampled_fraction']:.1f} % of samples"]
    if rep["stale_positions_interpolated"]:
        parts.insert(2, f"interpolated {rep['stale_positions_interpolated']} stale positions "
                        f"({100.0 * rep['stale_positions_interpolated'] / rows:.1f} %: repeated under new stamps)")
    if rep["nonfinite_dropped"]:
        parts.insert(2, f"dropped {rep['nonfinite_dropped']} non-finite rows")
    return "; ".join(parts)


def build_dataset(
    robot: RobotSpec,
    resampled: Resampled,
    measured: Measured,
    original: dict[str, Any],
    import_record: dict[str, Any],
    backend: str,
    match: JointMatch,
    notes: Sequence[str] = (),
) -> ImportResult:
    """Apply eq. 6 and assemble the dataset and its metadata.

    Args:
        robot: the robot (motor spec gives N·K per joint).
        resampled: the cleaned log; channels q, dq and ``current`` [A] or ``tau`` [N·m]; an
            optional ``tau_sensor`` [N·m] (a measured joint-torque sensor) is kept as it is.
        measured: which of current or torque the log carries.
        original: :func:`source_digest` of the input.
        import_record: format-specific mapping and units (stored under ``metadata["import"]``).
        backend: the importer module, for the metadata.
        match: the joint match.
        notes: importer remarks, shown before the joint and cleaning notes.

    Returns:
        The result (dataset, notes, summary line); ``output`` is None.

    Raises:
        InputError: a joint has no motor spec (N·K) in the motors file.
    """
    nk = robot.torque_per_amp()
    ch = resampled.channels
    if measured == "current":
        current = ch["current"]
        tau = torque_from_current(current, nk)
        how = "N*K*I (eq. 6) from the logged motor current"
    else:
        tau = ch["tau"]
        current = current_from_torque(tau, nk)
        how = "logged joint torque; current = tau / (N*K) (eq. 6 inverted)"
    record = {**import_record, "joints": match.as_dict(), "cleaning": resampled.report,
              "start_time_source_s": resampled.start_ns * 1e-9, "start_time_source_ns": resampled.start_ns}
    metadata = {
        **metadata_header(robot, "import", backend, resampled.report["rate_hz"], resampled.report["sample_time_s"]),
        "seed": None,
        "noise": None,
        "measured": measured,
        "tau": how,
        "original": original,
        "import": record,
    }
    ds = Dataset(resampled.t, ch["q"], ch["dq"], current, tau, names=robot.joints, metadata=metadata,
                 tau_sensor=ch.get("tau_sensor"))
    every = tuple(notes) + tuple(match.notes()) + resampled.notes
    return ImportResult(ds, every, _summary_line(original["file"], resampled))


def check_output(output: str | os.PathLike[str], inputs: Iterable[Path]) -> Path:
    """The output path, refusing to overwrite an input (inputs are never modified).

    Raises:
        OutputPathError: the output is one of the input files or inside the input bag.
    """
    out = Path(output)
    try:
        target = out.resolve()
    except RuntimeError:  # a symbolic link that points to itself
        raise OutputPathError(f"-o {out}: a symbolic link that points to itself (a loop); remove it or choose "
                              "another output name") from None
    for src in inputs:
        try:
            src = src.resolve()
        except RuntimeError:
            raise FileFormatError(f"{src}: a symbolic link that points to itself (a loop); give the file it "
                                  "should point to") from None
        if target == src or src in target.parents:
            raise OutputPathError(f"-o {out}: that would overwrite the input {src.name}; write the dataset elsewhere")
    return out

