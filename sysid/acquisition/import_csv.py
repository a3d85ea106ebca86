"""Importing a CSV log: a column mapping, unit flags, joint matching, cleaning, eq. 6.

With a header, columns are found by per-quantity templates, ``{joint}`` standing for the
joint name: ``--position '{joint}.q' --velocity '{joint}.dq' --current '{joint}.i'`` (or
``--torque '{joint}.tau'``), and optionally a measured joint-torque sensor beside them
(``--joint-torque '{joint}.tau_s'``, the dataset's ``tau_sensor``). The joints of the log are those the position template matches.
Without defaults given, the velocity is ``{joint}.dq`` when those columns exist (else it is
derived from the positions) and the drive signal ``{joint}.i`` (current) or ``{joint}.tau``
(torque). Without a header (or to name columns one by one) a mapping file gives them, by
0-based index or by header name, in YAML or JSON::

    time: 0
    joints:
      l_joint1: {position: 1, velocity: 2, current: 3}   # or torque: 3; velocity, joint_torque optional
      l_joint2: {position: 4, velocity: 5, current: 6}

Units: time in s, ms, us or ns, or ``samples`` for a sample-index time column (0, 1, 2, ...,
with the rate given by ``--rate``) (``--time-unit``); angles in rad or deg (positions and
velocities, ``--angle-unit``); current in A or mA; torque in N·m. Blank lines and lines
starting with ``#`` are skipped; line numbers in messages are those of the file (1-based).
A gzip-compressed file (``.csv.gz``, recognised by its magic bytes) is read directly. The file must be a
regular one within the input size limit, and may inflate to at most that limit
(:mod:`sysid.paths`: ``SYSID_MAX_INPUT_BYTES``, default 1 GiB).
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml

from sysid import yaml12
from sysid.acquisition.import_common import (
    CURRENT_SCALE,
    ImportOptions,
    ImportResult,
    Measured,
    build_dataset,
    match_joints,
    source_digest,
)
from sysid.acquisition.resample import Stream, resample_streams
from sysid.errors import DatasetError, FileFormatError, InputError, UnitError
from sysid.model.robot import RobotSpec
from sysid.paths import read_input_bytes, read_input_text, shown

__all__ = ["TIME_SCALE", "TIME_UNITS", "CsvOptions", "import_csv", "load_column_map"]

TIME_SCALE: dict[str, float] = {"s": 1e9, "ms": 1e6, "us": 1e3, "ns": 1.0}
"""Factor from a time unit to ns (``samples``, a sample index, takes ``1e9 / rate``)."""
TIME_UNITS = (*TIME_SCALE, "samples")

_QUANTITIES = ("position", "velocity", "current", "torque", "joint_torque")


@dataclass(frozen=True)
class CsvOptions:
    """How to read a CSV log.

    Attributes:
        time_col: name (with a header) or 0-based index of the time column.
        time_unit: ``s``, ``ms``, ``us``, ``ns``, or ``samples`` (a sample index; the rate
            comes from ``--rate``, :attr:`CleanOptions.rate_hz`).
        angle_unit: ``rad`` or ``deg``, for positions and velocities (deg/s).
        position: column template with ``{joint}`` for the positions.
        velocity: template for the velocities; None: ``{joint}.dq`` if present, else derive;
            ``""``: derive from the positions.
        current: template for the motor currents, or None.
        torque: template for the joint torques [N·m], or None (give at most one of the two;
            with neither, ``{joint}.i`` then ``{joint}.tau`` are tried).
        joint_torque: template for a measured joint-torque sensor [N·m] (the dataset's
            ``tau_sensor``), or None.
        current_unit: ``A`` or ``mA``.
        header: the first non-comment line names the columns.
        columns: a column map (see the module docstring; from :func:`load_column_map`)
            replacing the templates; required without a header.
        delimiter: the field separator (one character).
    """

    time_col: str = "t"
    time_unit: Literal["s", "ms", "us", "ns", "samples"] = "s"
    angle_unit: Literal["rad", "deg"] = "rad"
    position: str = "{joint}.q"
    velocity: str | None = None
    current: str | None = None
    torque: str | None = None
    joint_torque: str | None = None
    current_unit: Literal["A", "mA"] = "A"
    header: bool = True
    columns: Mapping[str, Any] | None = None
    delimiter: str = ","

    def __post_init__(self) -> None:
        if self.time_unit not in TIME_UNITS:
            raise UnitError(f"--time-unit: expected one of {list(TIME_UNITS)}, got {self.time_unit!r}")
        if self.angle_unit not in ("rad", "deg"):
            raise UnitError(f"--angle-unit: expected 'rad' or 'deg', got {self.angle_unit!r}")
        if self.current_unit not in CURRENT_SCALE:
            raise UnitError(f"--current-unit: expected one of {list(CURRENT_SCALE)}, got {self.current_unit!r}")
        if self.current is not None and self.torque is not None:
            raise InputError("--current and --torque: give one of them (the log carries current or torque)")
        for flag, template in (("--position", self.position), ("--velocity", self.velocity),
                               ("--current", self.current), ("--torque", self.torque),
                               ("--joint-torque", self.joint_torque)):
            if template and template.count("{joint}") != 1:
                raise InputError(f"{flag} {template!r}: expected a column template with '{{joint}}' once, "
                                 "e.g. '{joint}.q'")
        if len(self.delimiter) != 1 or self.delimiter in "\r\n\"'#":
            raise InputError(f"--delimiter: expected one character such as ',' ';' or a tab, got {self.delimiter!r}")
        if not self.header and self.columns is None:
            raise InputError("--no-header needs --columns FILE (a YAML/JSON column map: time index and, per joint, "
                             "position / velocity / current or torque indices)")


def load_column_map(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read and check a column map file (YAML or JSON; see the module docstring).

    Raises:
        FileFormatError: unreadable file, or a map without ``time`` and ``joints`` entries of the
            right form.
    """
    path = Path(path)
    text = read_input_text(path, what="--columns")  # a regular file within the size limit
    try:
        data = yaml12.safe_load(text)
    except yaml.YAMLError as exc:
        raise FileFormatError(
            f"--columns {path}: cannot read it as YAML/JSON ({type(exc).__name__}); fix the file"
        ) from None
    example = "e.g. {time: 0, joints: {j1: {position: 1, velocity: 2, current: 3}}}"
    joints = data.get("joints") if isinstance(data, dict) else None
    if not isinstance(joints, dict) or not joints or "time" not in data:
        raise FileFormatError(f"--columns {path}: expected a 'time' column and a non-empty 'joints' mapping, {example}")
    for joint, spec in data["joints"].items():
        keys = set(spec) if isinstance(spec, dict) else set()
        if not isinstance(spec, dict) or "position" not in keys or keys - set(_QUANTITIES) or \
                ("current" in keys) == ("torque" in keys):
            raise FileFormatError(f"--columns {path}: joint {joint!r} needs position, optional velocity and exactly one of "
                             f"current or torque, got {sorted(keys)}; {example}")
    kinds = {"current" if "current" in s else "torque" for s in data["joints"].values()}
    if len(kinds) > 1:
        raise FileFormatError(f"--columns {path}: some joints give current and some torque; give the same for every joint")
    return {"time": data["time"], "joints": {str(k): dict(v) for k, v in data["joints"].items()}}


@dataclass
class _Table:
    """The data lines of the file and what its header says."""

    path: Path
    header: list[str] | None
    lines: list[str]
    numbers: np.ndarray  # (R,) file line number of each data line
    n_fields: int
    ends_newline: bool


def _read_table(path: Path, options: CsvOptions) -> _Table:
    raw = read_input_bytes(path, what="log", gunzip=True, error=DatasetError)  # a regular file, within the size and inflation limit
    if not raw:
        raise DatasetError(f"{path}: the file is empty (0 bytes); export the log again")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise DatasetError(f"{path}: not UTF-8 text (byte {exc.start}); export the log as UTF-8 CSV") from None
    all_lines = text.splitlines()
    keep = [i for i, line in enumerate(all_lines) if line.strip() and not line.lstrip().startswith("#")]
    header = None
    if options.header:
        if not keep:
            raise DatasetError(f"{path}: no header line (the file holds only blank or # lines); export the log again")
        header = [f.strip().strip('"').strip("'").strip() for f in all_lines[keep[0]].split(options.delimiter)]
        keep = keep[1:]
        if len(header) < 2:
            raise DatasetError(f"{path}: the header {shown(header)} has one column with delimiter "
                               f"{options.delimiter!r}; give the right --delimiter")
        _check_unique(path, header)
    if not keep:
        raise DatasetError(f"{path}: no data rows{' after the header' if header else ''}; export the log again")
    lines = [all_lines[i] for i in keep]
    n_fields = len(header) if header is not None else lines[0].count(options.delimiter) + 1
    return _Table(path, header, lines, np.asarray(keep, dtype=np.int64) + 1, n_fields,
                  text.endswith(("\n", "\r")))


def _check_unique(path: Path, header: list[str]) -> None:
    """Refuse a header naming one column twice: which copy is the joint's would be a guess."""
    first: dict[str, int] = {}
    for k, name in enumerate(header):
        if name and name in first:
            raise DatasetError(f"{path}: the header names column {name!r} twice (columns {first[name]} and {k}, "
                               "0-based); rename or drop one copy")
        first.setdefault(name, k)


def _column_index(table: _Table, ref: Any, what: str) -> int:
    """A column given by header name or 0-based index."""
    if table.header is not None and isinstance(ref, str) and ref in table.header:
        return table.header.index(ref)
    if isinstance(ref, int) or (isinstance(ref, str) and ref.strip().isdigit()):
        index = int(ref)
        if 0 <= index < table.n_fields:
            return index
    have = table.header if table.header is not None else f"{table.n_fields} columns (0..{table.n_fields - 1})"
    raise DatasetError(f"{table.path}: no column {shown(repr(ref))} for {what}; the file has {shown(have, 400)}; fix the flag or column map")


def _describe(table: _Table, index: int) -> str:
    return f"column {shown(repr(table.header[index]))}" if table.header is not None else f"column {index}"


def _template_columns(table: _Table, template: str) -> dict[str, int]:
    """Joint name -> column index of the header columns matching the template."""
    assert table.header is not None
    prefix, suffix = template.split("{joint}")
    pattern = re.compile(f"^{re.escape(prefix)}(?P<joint>.+){re.escape(suffix)}$")
    return {m["joint"]: i for i, name in enumerate(table.header) if (m := pattern.match(name))}


def _layout(table: _Table, options: CsvOptions) -> tuple[int, dict[str, dict[str, int]], Measured, dict[str, Any]]:
    """(time column, joint -> quantity -> column, measured, mapping record) from the options."""
    if options.columns is not None:
        time = _column_index(table, options.columns["time"], "time")
        joints = {j: {k: _column_index(table, v, f"{j} {k}") for k, v in spec.items()}
                  for j, spec in options.columns["joints"].items()}
        measured: Measured = "current" if all("current" in s for s in joints.values()) else "torque"
        return time, joints, measured, {"column_map": options.columns}
    time = _column_index(table, options.time_col, "time (--time-col)")
    positions = _template_columns(table, options.position)
    if not positions:
        raise DatasetError(f"{table.path}: no column matches --position {options.position!r}; the header is "
                           f"{shown(table.header, 400)}; give the template of the position columns")
    templates: dict[str, str | None] = {"velocity": options.velocity}
    if options.velocity is None:
        found = _template_columns(table, "{joint}.dq")
        templates["velocity"] = "{joint}.dq" if any(j in found for j in positions) else ""
    if options.current is None and options.torque is None:
        for kind, template in (("current", "{joint}.i"), ("torque", "{joint}.tau")):
            if any(j in _template_columns(table, template) for j in positions):
                templates[kind] = template
                break
        else:
            raise DatasetError(f"{table.path}: no current or torque columns ('{{joint}}.i' / '{{joint}}.tau' absent; "
                               f"header {shown(table.header, 400)}); give --current TEMPLATE or --torque TEMPLATE")
    else:
        templates["current" if options.current is not None else "torque"] = options.current or options.torque
    if options.joint_torque:
        templates["joint_torque"] = options.joint_torque
    measured = "current" if "current" in templates else "torque"
    joints = {j: {"position": c} for j, c in positions.items()}
    for kind, template in templates.items():
        if not template:
            continue
        found = _template_columns(table, template)
        for joint, spec in joints.items():
            if joint in found:
                spec[kind] = found[joint]
    record = {"templates": {"position": options.position, **{k: v or None for k, v in templates.items()}}}
    return time, joints, measured, record


def _truncated(table: _Table, k: int, detail: str) -> DatasetError | None:
    """The error for a bad last line of a file without a final newline (a cut-off write)."""
    if k == len(table.lines) - 1 and not table.ends_newline:
        return DatasetError(f"{table.path}: truncated at line {int(table.numbers[k])} ({detail}, no final "
                            "newline); delete that incomplete line or export the log again")
    return None


def _field_error(table: _Table, options: CsvOptions) -> None:
    """Raise a one-line error for the first line whose field count differs (if any)."""
    d = options.delimiter
    for k, line in enumerate(table.lines):
        got = line.count(d) + 1
        if got != table.n_fields:
            if got < table.n_fields and (cut := _truncated(table, k, f"{got} of {table.n_fields} fields")):
                raise cut
            raise DatasetError(f"{table.path}: line {int(table.numbers[k])} has {got} fields, expected "
                               f"{table.n_fields}; repair or delete that line (or give the right --delimiter)")


def _parse(table: _Table, used: list[int], options: CsvOptions) -> np.ndarray:
    """(R, len(used)) float64 values of the used columns; one-line errors naming the line."""
    _field_error(table, options)
    try:
        return np.loadtxt(table.lines, delimiter=options.delimiter, usecols=used, dtype=np.float64,
                          ndmin=2, comments=None, quotechar='"')
    except ValueError:
        pass
    for k, line in enumerate(table.lines):  # slow path: find the culprit
        fields = line.split(options.delimiter)
        for index in used:
            text = fields[index].strip().strip('"')
            try:
                float(text)
            except ValueError:
                shown = "empty" if not text else f"{text[:20]!r}"
                what = f"{_describe(table, index)} is {shown}"
                raise _truncated(table, k, what) or DatasetError(
                    f"{table.path}: line {int(table.numbers[k])}, {what}, not a number; repair or delete that line"
                ) from None
    raise DatasetError(f"{table.path}: cannot parse the numbers; check --delimiter and the file")


def import_csv(
    path: str | os.PathLike[str],
    robot: RobotSpec,
    csv: CsvOptions | None = None,
    options: ImportOptions | None = None,
) -> ImportResult:
    """Import a CSV log into a dataset on a uniform grid.

    Args:
        path: the CSV file (never modified).
        robot: the robot; its identified joints must all be in the log.
        csv: column mapping and units (defaults: see :class:`CsvOptions`).
        options: joint renaming, ``strict`` and cleaning options.

    Returns:
        The dataset (t (M,) [s] from 0; q (M, n) [rad], dq [rad/s], current [A],
        tau [N·m]; joints in ``robot.joints`` order; metadata per
        :mod:`sysid.acquisition.import_common`), notes and the summary line.

    Raises:
        DatasetError: empty, truncated or malformed file, missing columns, non-finite values,
            time going backwards, gaps over ``max_gap_s`` (messages name the line).
        JointMismatchError: joints missing (or unknown with ``strict``).
        InputError: bad options, or a joint without a motor spec.
    """
    path = Path(path)
    csv = csv or CsvOptions()
    options = options or ImportOptions()
    table = _read_table(path, csv)
    time_col, joints, measured, record = _layout(table, csv)
    match = match_joints(list(joints), robot, options, str(path))
    log_names = match.log_names
    with_velocity = [j for j in log_names if "velocity" in joints[j]]
    if with_velocity and len(with_velocity) < len(log_names):
        missing = [j for j in log_names if "velocity" not in joints[j]]
        raise DatasetError(f"{path}: velocity columns exist for {with_velocity} but not for {missing}; give a "
                           "velocity column for every joint, or --velocity '' to derive all from positions")
    if csv.velocity and csv.columns is None and not with_velocity:
        raise DatasetError(f"{path}: no column matches --velocity {csv.velocity!r} for {list(log_names)}; the header "
                           f"is {shown(table.header, 400)}; fix the template or pass --velocity '' to derive from positions")
    present = ["velocity"] if with_velocity else []
    drive = "current" if measured == "current" else "torque"
    absent = [j for j in log_names if drive not in joints[j]]
    if absent:
        raise DatasetError(f"{path}: no {drive} column for joint(s) {absent}; fix --{drive} or the column map")
    kinds = ["position"] + present + [drive]
    if any("joint_torque" in joints[j] for j in log_names) or csv.joint_torque:
        lacking = [j for j in log_names if "joint_torque" not in joints[j]]
        if lacking:
            raise DatasetError(f"{path}: no joint-torque sensor column for joint(s) {lacking}; fix --joint-torque "
                               "or the column map")
        kinds.append("joint_torque")
    used = [time_col] + [joints[j][k] for k in kinds for j in log_names]
    values = _parse(table, used, csv)
    t_raw = values[:, 0]
    if not np.isfinite(t_raw).all():
        k = int(np.argmin(np.isfinite(t_raw)))
        raise DatasetError(f"{path}: line {int(table.numbers[k])}, {_describe(table, time_col)} (time) is {t_raw[k]}; "
                           "repair or delete that line")
    if csv.time_unit == "samples":
        if options.clean.rate_hz is None:
            raise UnitError(f"{path}: --time-unit samples needs --rate HZ, the rate of the sample index "
                             f"in {_describe(table, time_col)} (e.g. --rate 1000)")
        scale = 1e9 / options.clean.rate_hz
    else:
        scale = TIME_SCALE[csv.time_unit]
    t_ns = np.round((t_raw - t_raw[0]) * scale).astype(np.int64)
    n = len(log_names)
    angle = math.pi / 180.0 if csv.angle_unit == "deg" else 1.0
    scale = {"position": angle, "velocity": angle, "current": CURRENT_SCALE[csv.current_unit], "torque": 1.0,
             "joint_torque": 1.0}
    channel_of = {"position": "q", "velocity": "dq", "current": "current", "torque": "tau", "joint_torque": "tau_sensor"}
    channels, columns = {}, {}
    for b, kind in enumerate(kinds):
        block = values[:, 1 + b * n : 1 + (b + 1) * n]
        channels[channel_of[kind]] = block * scale[kind] if scale[kind] != 1.0 else block
        columns[channel_of[kind]] = [_describe(table, joints[j][kind]) for j in log_names]
    stream = Stream(str(path), "line", t_ns, table.numbers, robot.joints, channels, columns)
    resampled = resample_streams([stream], options.clean)
    record = {
        "format": "csv",
        "delimiter": csv.delimiter,
        "header": table.header is not None,
        "time": {"column": table.header[time_col] if table.header else time_col, "unit": csv.time_unit,
                 "first_value": float(t_raw[0])},
        "angle_unit": csv.angle_unit,
        "current_unit": csv.current_unit if measured == "current" else None,
        "torque_unit": "N*m" if measured == "torque" else None,
        "velocity": "logged" if present else "derived from positions",
        **record,
        "columns": {m: {k: table.header[joints[j][k]] if table.header else joints[j][k] for k in kinds}
                    for j, m in zip(log_names, robot.joints)},
    }
    notes = [] if table.ends_newline else [
        f"{path} does not end with a newline: if its last line (line {int(table.numbers[-1])}) was cut short, "
        "its values are wrong; check it"]
    return build_dataset(robot, resampled, measured, source_digest(path), record,
                         "sysid.acquisition.import_csv", match, notes)

