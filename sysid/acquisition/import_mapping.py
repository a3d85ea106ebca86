"""How a log maps onto a robot, written once: the mapping file and the command-line flags.

``sysid import`` and ``sysid fit`` read logs with the same options. They can be given as
flags, or once in a mapping file (``--mapping map.yaml``) whose keys are the flags' names
without dashes (``-`` or ``_``); flags given on the command line override the file::

    # Kinova Gen3 logs (../shared/real/kinova_gen3): Time is a sample index at 1 kHz
    format: csv            # auto (default), csv or bag
    time-col: Time
    time-unit: samples
    rate: 1000
    position: "Position{joint}"
    velocity: "Velocity{joint}"
    current: "Cur{joint}"  # or torque: "Torque{joint}"
    map: {"1": joint_1, "2": joint_2}     # or a list of "LOG=MODEL" strings

Keys: ``format``, ``map``, ``strict``, ``rate``, ``max-gap``, ``interp``, ``drop-nonfinite``;
for CSV logs ``time-col``, ``time-unit``, ``angle-unit``, ``position``, ``velocity``,
``current``, ``torque``, ``joint-torque`` (a torque sensor beside the current), ``current-unit``, ``no-header``, ``columns`` (a column map file,
relative to the mapping file), ``delimiter``; for ROS 2 bags ``topic``, ``current-from``,
``effort-unit``, ``stamp``.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import yaml

from sysid import yaml12
from sysid.acquisition.import_bag import BagOptions
from sysid.acquisition.import_common import ImportOptions, parse_joint_map
from sysid.acquisition.import_csv import CsvOptions, load_column_map
from sysid.acquisition.resample import CleanOptions
from sysid.errors import FileFormatError, InputError, UnitError
from sysid.paths import read_input_text

__all__ = ["BAG_KEYS", "CLEAN_KEYS", "CSV_KEYS", "LogMapping", "load_mapping_file", "log_mapping"]

CSV_KEYS = ("time-col", "time-unit", "angle-unit", "position", "velocity", "current", "torque", "current-unit",
            "no-header", "columns", "delimiter", "joint-torque")
BAG_KEYS = ("topic", "current-from", "effort-unit", "stamp")
CLEAN_KEYS = ("format", "map", "strict", "rate", "max-gap", "interp", "drop-nonfinite")
_ALL = frozenset(CSV_KEYS + BAG_KEYS + CLEAN_KEYS)


@dataclass(frozen=True)
class LogMapping:
    """Everything needed to read one robot's logs.

    Attributes:
        fmt: ``auto``, ``csv`` or ``bag``.
        values: the given options by flag name (no dashes), after the file and flags merge.
        options: joint renaming, ``strict`` and cleaning.
        source: the mapping file, or None.
    """

    fmt: Literal["auto", "csv", "bag"] = "auto"
    values: Mapping[str, Any] = field(default_factory=dict)
    options: ImportOptions = field(default_factory=ImportOptions)
    source: Path | None = None

    def __post_init__(self) -> None:
        if self.fmt not in ("auto", "csv", "bag"):
            raise InputError(f"--format: expected 'auto', 'csv' or 'bag', got {self.fmt!r}")

    def for_kind(self, kind: Literal["csv", "bag"], src: str | os.PathLike[str]) -> CsvOptions | BagOptions:
        """The CSV or bag options for a log of that kind.

        Raises:
            InputError: options of the other kind given, or a bag without ``effort-unit``.
        """
        wrong = BAG_KEYS if kind == "csv" else CSV_KEYS
        stray = [k for k in wrong if self.values.get(k) is not None]
        if stray:
            theirs, mine = ("ROS 2 bags", "CSV log") if kind == "csv" else ("CSV logs", "ROS 2 bag")
            where = f" (or its key in {self.source})" if self.source else ""
            raise InputError(f"--{stray[0]} applies to {theirs}, and {src} is a {mine}; drop the flag{where} "
                             "or give --format")
        v = self.values
        if kind == "csv":
            given = {"time_col": v.get("time-col"), "time_unit": v.get("time-unit"), "angle_unit": v.get("angle-unit"),
                     "position": v.get("position"), "velocity": v.get("velocity"), "current": v.get("current"),
                     "torque": v.get("torque"), "current_unit": v.get("current-unit"),
                     "joint_torque": v.get("joint-torque")}
            delimiter = v.get("delimiter")
            if delimiter is not None:
                given["delimiter"] = "\t" if delimiter in ("tab", "\\t") else str(delimiter)
            columns = v.get("columns")
            return CsvOptions(**{k: (str(x) if k != "velocity" else x) for k, x in given.items() if x is not None},
                              header=not v.get("no-header"),
                              columns=load_column_map(columns) if columns else None)
        if v.get("effort-unit") is None:
            raise UnitError(f"{src}: a ROS 2 bag needs --effort-unit A|mA|Nm: say whether the effort field holds "
                             "a current (A, mA) or a joint torque (Nm)")
        given = {"topic": v.get("topic"), "current_from": v.get("current-from"), "stamp": v.get("stamp")}
        return BagOptions(str(v["effort-unit"]), **{k: x for k, x in given.items() if x is not None})  # type: ignore[arg-type]

    def with_rate(self, rate_hz: float) -> LogMapping:
        """The same mapping with the grid rate fixed (for the second and later logs of one fit)."""
        clean = self.options.clean
        options = ImportOptions(self.options.joint_map, self.options.strict,
                                CleanOptions(rate_hz, clean.max_gap_s, clean.position_interp, clean.drop_nonfinite))
        return LogMapping(self.fmt, self.values, options, self.source)


def load_mapping_file(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read a mapping file (YAML or JSON; see the module docstring) into ``{flag name: value}``.

    Raises:
        FileFormatError: unreadable file, not a mapping, or an unknown key.
    """
    path = Path(path)
    text = read_input_text(path, what="--mapping")  # a regular file within the size limit
    try:
        data = yaml12.safe_load(text)
    except yaml.YAMLError as exc:
        raise FileFormatError(f"--mapping {path}: cannot read it as YAML/JSON ({type(exc).__name__}); fix the file") from None
    if not isinstance(data, dict):
        raise FileFormatError(f"--mapping {path}: expected a mapping of option names to values, e.g. 'time-col: Time'")
    out: dict[str, Any] = {}
    for key, value in data.items():
        name = str(key).replace("_", "-")
        if name not in _ALL:
            raise FileFormatError(f"--mapping {path}: unknown key {key!r}; keys are {sorted(_ALL)}")
        out[name] = value
    if isinstance(out.get("map"), dict):
        out["map"] = [f"{k}={v}" for k, v in out["map"].items()]
    if out.get("columns"):
        columns = Path(str(out["columns"]))
        out["columns"] = columns if columns.is_absolute() else path.parent / columns
    return out


def log_mapping(flags: Mapping[str, Any], mapping_file: str | os.PathLike[str] | None = None) -> LogMapping:
    """Merge a mapping file and command-line flags (flags win) into a :class:`LogMapping`.

    Args:
        flags: flag name (no dashes) -> value, None (or an empty list) when not given.
        mapping_file: the ``--mapping`` file, or None.

    Raises:
        InputError: bad values or keys (see :class:`CsvOptions`, :class:`BagOptions`,
            :class:`CleanOptions`).
    """
    values = load_mapping_file(mapping_file) if mapping_file is not None else {}
    for key, value in flags.items():
        if key not in _ALL:
            raise InputError(f"log_mapping: unknown option {key!r}")
        if value is not None and value is not False and value != []:
            values[key] = value
    fmt = str(values.get("format") or "auto")
    try:
        rate = None if values.get("rate") is None else float(values["rate"])
        max_gap = float(values.get("max-gap", 0.1))
    except (TypeError, ValueError):
        raise InputError(f"--rate/--max-gap: expected numbers, got {values.get('rate')!r}, "
                         f"{values.get('max-gap')!r}") from None
    clean = CleanOptions(rate, max_gap, str(values.get("interp", "cubic")),  # type: ignore[arg-type]
                         bool(values.get("drop-nonfinite", False)))
    options = ImportOptions(parse_joint_map([str(x) for x in values.get("map") or []]),
                            bool(values.get("strict", False)), clean)
    return LogMapping(fmt, values, options, Path(mapping_file) if mapping_file is not None else None)  # type: ignore[arg-type]
