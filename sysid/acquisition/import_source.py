"""The fit's inputs as blocks, whatever they are: sysid datasets, CSV logs, ROS 2 bags.

``sysid fit`` reads its inputs through a :class:`LogSource`: a dataset MCAP file written by
``sysid record``/``sysid import`` is streamed as it is
(:func:`sysid.dataset.iter_dataset_chunks`); a CSV log (``.csv``, ``.csv.gz``) or a ROS 2 bag
is imported in memory with the same mapping as ``sysid import`` (:mod:`.import_mapping`),
checked and cleaned the same way, and handed on in blocks of the same size. Nothing is
written: the fit's only output stays params.json. ``sysid import`` remains the way to archive
a log as a dataset.

An MCAP file is read as a ROS 2 bag (not a dataset) when ``--format bag`` or a bag option
(``--effort-unit``, ``--topic``, ...) is given.

Every log of one fit lands on one grid: the first imported log's rate (``--rate``, or its
median step) is imposed on the later ones.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sysid.acquisition.import_mapping import BAG_KEYS, LogMapping
from sysid.model.robot import RobotSpec
from sysid.paths import check_input

__all__ = ["LogSource", "is_dataset_file"]

_MCAP_MAGIC = b"\x89MCAP0\r\n"


def is_dataset_file(path: str | os.PathLike[str]) -> bool:
    """True for an MCAP file (by suffix or magic bytes): a sysid dataset, read as it is.

    Raises:
        FileFormatError: missing, a pipe, FIFO, device or socket, or a symbolic-link loop.
    """
    path = Path(path)
    check_input(path, what="log", folder_ok=True)  # never opens a pipe or device (it would block or lose bytes)
    if path.is_dir():
        return False
    if path.suffix.lower() in (".mcap", ".partial"):
        return True
    try:
        with open(path, "rb") as stream:
            return stream.read(len(_MCAP_MAGIC)) == _MCAP_MAGIC
    except OSError:
        return False


@dataclass
class LogSource:
    """Reads the fit's inputs (see the module docstring).

    Attributes:
        robot: the robot the logs belong to.
        mapping: how CSV logs and bags map onto it (defaults: :class:`LogMapping`).
        report: called with one line per imported log (its notes and summary), or None.
        imported: path -> the import record of each log imported so far (summary, cleaning).
    """

    robot: RobotSpec
    mapping: LogMapping = field(default_factory=LogMapping)
    report: Callable[[str], None] | None = None
    imported: dict[str, dict[str, Any]] = field(default_factory=dict)
    _datasets: dict[str, Any] = field(default_factory=dict, repr=False)

    def reads_dataset(self, path: str | os.PathLike[str]) -> bool:
        """Whether :meth:`chunks` streams ``path`` as a sysid dataset MCAP file (not through an importer)."""
        as_bag = self.mapping.fmt == "bag" or any(self.mapping.values.get(k) is not None for k in BAG_KEYS)
        return not as_bag and is_dataset_file(Path(path))

    def chunks(self, path: str | os.PathLike[str], max_samples: int) -> Iterator:
        """Consecutive :class:`sysid.dataset.Dataset` blocks of at most ``max_samples`` samples.

        Raises:
            DatasetError, InputError, JointMismatchError: what the reader or importer raises.
        """
        path = Path(path)
        if self.reads_dataset(path):
            from sysid.dataset import iter_dataset_chunks

            yield from iter_dataset_chunks(path, max_samples)
            return
        ds = self._datasets.get(str(path))
        if ds is None:
            ds = self._import(path)
        for start in range(0, ds.n_samples, max_samples):
            stop = min(start + max_samples, ds.n_samples)
            yield ds.slice_rows(start, stop)  # every channel, the joint-torque sensor's too

    def _import(self, path: Path):
        """Import one log (once: the fit's cross-validation reads its inputs several times)."""
        from sysid.acquisition.importer import import_log

        result = import_log(path, self.robot, mapping=self.mapping)
        ds = result.dataset
        if self.mapping.options.clean.rate_hz is None:
            self.mapping = self.mapping.with_rate(float(ds.metadata["rate_hz"]))  # one grid for every log
        self.imported[str(path)] = {"summary": result.summary, "notes": list(result.notes),
                                    "rate_hz": ds.metadata["rate_hz"], "measured": ds.metadata["measured"],
                                    "cleaning": ds.metadata["import"]["cleaning"]}
        if self.report is not None:
            for note in result.notes:
                self.report(f"note: {note}")
            self.report(result.summary)
        self._datasets[str(path)] = ds
        return ds

    def describe(self, path: str | os.PathLike[str]) -> dict[str, Any]:
        """What params.json records of an input: the import record when it was a log, else nothing."""
        record = self.imported.get(str(Path(path)))
        return {} if record is None else {"imported": {k: v for k, v in record.items() if k != "notes"}}
