"""One entry point for ``sysid import``: pick the importer by the input, import, write the dataset.

``import_log`` returns the dataset; ``import_to_file`` also writes it atomically with
:func:`sysid.dataset.write_dataset` (temporary file, then rename: nothing is left behind on
an error) and refuses an output path that would overwrite the input.
"""

from __future__ import annotations

import os
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Literal

from sysid.acquisition.import_bag import BagOptions, import_bag
from sysid.acquisition.import_common import ImportOptions, ImportResult, check_output
from sysid.acquisition.import_csv import CsvOptions, import_csv
from sysid.acquisition.import_limits import check_against_limits
from sysid.errors import DatasetError, InputError, UnitError
from sysid.paths import check_input

if TYPE_CHECKING:
    from sysid.acquisition.import_mapping import LogMapping
    from sysid.model.robot import RobotSpec

__all__ = ["Format", "detect_format", "import_log", "import_to_file"]

Format = Literal["auto", "csv", "bag"]
_MCAP_MAGIC = b"\x89MCAP0\r\n"


def detect_format(src: str | os.PathLike[str]) -> Literal["csv", "bag"]:
    """``bag`` for a directory or an MCAP file (by suffix or magic bytes), else ``csv``.

    Raises:
        DatasetError: the path does not exist.
        FileFormatError: a pipe, FIFO, device or socket (:func:`sysid.paths.check_input`), or a
            symbolic-link loop.
    """
    path = Path(src)
    if not os.path.lexists(path):
        raise DatasetError(f"{path}: no such file or directory; give a CSV log or a ROS 2 bag (.mcap or its directory)")
    check_input(path, what="log", folder_ok=True)  # a pipe or device: refused before its first bytes are read
    if path.is_dir():
        return "bag"
    if path.suffix.lower() == ".mcap":
        return "bag"
    try:
        with open(path, "rb") as stream:
            head = stream.read(len(_MCAP_MAGIC))
    except OSError as exc:
        raise DatasetError(f"{path}: cannot read the file ({exc.strerror}); check its permissions") from None
    return "bag" if head == _MCAP_MAGIC else "csv"


def import_log(
    src: str | os.PathLike[str],
    robot: RobotSpec,
    *,
    fmt: Format = "auto",
    csv: CsvOptions | None = None,
    bag: BagOptions | None = None,
    options: ImportOptions | None = None,
    mapping: LogMapping | None = None,
) -> ImportResult:
    """Import a CSV log or a ROS 2 bag into a dataset on a uniform grid.

    Args:
        src: the CSV file, ``.mcap`` file or bag directory (never modified).
        robot: the robot the log belongs to.
        fmt: ``csv``, ``bag`` or ``auto`` (:func:`detect_format`).
        csv: CSV column mapping and units (defaults when None).
        bag: bag topics and effort unit; required for a bag.
        options: joint renaming, ``strict``, cleaning.
        mapping: all of the above at once (a ``--mapping`` file merged with flags); when
            given, ``fmt``, ``csv``, ``bag`` and ``options`` come from it.

    Returns:
        The import result (dataset, notes, summary line).

    Raises:
        InputError: a bag without ``bag`` options, or an unknown ``fmt``.
        UnitError: a current or torque beyond its limit by more than
            :data:`sysid.acquisition.import_limits.LIMIT_FACTOR` (a unit mistake).
        DatasetError, JointMismatchError: see :func:`import_csv` and :func:`import_bag`.
    """
    if mapping is not None:
        fmt, options = mapping.fmt, mapping.options
        kind = detect_format(src) if fmt == "auto" else fmt
        if kind == "csv":
            csv = mapping.for_kind("csv", src)  # type: ignore[assignment]
        elif kind == "bag":
            bag = mapping.for_kind("bag", src)  # type: ignore[assignment]
    kind = detect_format(src) if fmt == "auto" else fmt
    if kind == "csv":
        result = import_csv(src, robot, csv, options)
    elif kind == "bag":
        if bag is None:
            raise UnitError(f"{src}: a ROS 2 bag needs --effort-unit A|mA|Nm (what its effort field holds)")
        result = import_bag(src, robot, bag, options)
    else:
        raise InputError(f"--format: expected 'auto', 'csv' or 'bag', got {fmt!r}")
    check_against_limits(result.dataset, robot, str(src))  # mA read as A: refused, not fitted to nonsense
    return result


def import_to_file(
    src: str | os.PathLike[str],
    output: str | os.PathLike[str],
    robot: RobotSpec,
    *,
    fmt: Format = "auto",
    csv: CsvOptions | None = None,
    bag: BagOptions | None = None,
    options: ImportOptions | None = None,
    mapping: LogMapping | None = None,
) -> ImportResult:
    """:func:`import_log`, then write the dataset to ``output`` atomically.

    Raises:
        InputError: ``output`` is the input or inside the input bag.
        DatasetError: the output directory is missing or not writable, or an import error.
    """
    out = check_output(output, [Path(src)])
    result = import_log(src, robot, fmt=fmt, csv=csv, bag=bag, options=options, mapping=mapping)
    from sysid.dataset import write_dataset  # mcap: only when a dataset file is written

    return replace(result, output=write_dataset(result.dataset, out))
