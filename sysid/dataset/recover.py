"""Crash recovery: a ``NAME.mcap.partial`` left by a killed recorder -> a complete, indexed ``NAME.mcap``.

:class:`~sysid.dataset.DatasetWriter` streams samples into ``NAME.mcap.partial`` and renames it
when the recording ends. A recorder killed (SIGKILL, power loss) leaves the ``.partial`` file: a
valid MCAP header and whole chunks up to the last flush, but no summary, no index and no
footer, so indexed readers (``mcap``'s seeking reader, rosbags) refuse it. :func:`recover`
reads every whole sample (the reader stops at the first cut record) and writes them again with
:func:`~sysid.dataset.write_dataset`: summary, chunk indexes and footer, written atomically.
The ``.partial`` file is never modified. :func:`find_partials` lists them in a folder, for
``sysid fit DIR`` to point at them.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass
from pathlib import Path

from sysid.errors import DatasetError

__all__ = ["PARTIAL_SUFFIX", "Recovery", "default_recovered_path", "find_partials", "recover"]

PARTIAL_SUFFIX = ".partial"


@dataclass(frozen=True)
class Recovery:
    """What :func:`recover` saved.

    Attributes:
        source: the ``.partial`` file read. output: the complete ``.mcap`` written.
        n_samples: samples saved. n_joints: joints. duration_s: time of the last sample minus
        the first [s]. truncated: whether the reader reported a cut (the usual case).
        notes: the reader's warnings, one line each.
    """

    source: Path
    output: Path
    n_samples: int
    n_joints: int
    duration_s: float
    truncated: bool
    notes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.n_samples < 1 or self.n_joints < 1:
            raise DatasetError(f"recovery of {self.source}: expected samples and joints, got "
                               f"{self.n_samples} x {self.n_joints}")

    def as_dict(self) -> dict:
        """JSON-friendly summary (what ``sysid recover --json`` prints)."""
        return {"source": str(self.source), "output": str(self.output), "n_samples": self.n_samples,
                "n_joints": self.n_joints, "duration_s": self.duration_s, "truncated": self.truncated,
                "notes": list(self.notes)}


def default_recovered_path(partial: str | os.PathLike[str]) -> Path:
    """``run.mcap.partial`` -> ``run.mcap`` (``x.partial`` -> ``x.mcap``)."""
    partial = Path(partial)
    name = partial.name.removesuffix(PARTIAL_SUFFIX)
    return partial.with_name(name if name.endswith(".mcap") else f"{name}.mcap")


def find_partials(folder: str | os.PathLike[str]) -> list[Path]:
    """The ``*.partial`` files of a folder (not recursive), sorted by name."""
    return sorted(p for p in Path(folder).glob(f"*{PARTIAL_SUFFIX}") if p.is_file())


def recover(partial: str | os.PathLike[str], output: str | os.PathLike[str] | None = None) -> Recovery:
    """Save every whole sample of a killed recording as a complete, indexed MCAP file.

    Args:
        partial: the ``.partial`` file (any MCAP file sysid wrote works too; it is not modified).
        output: the ``.mcap`` to write (atomically); default :func:`default_recovered_path`.

    Returns:
        The :class:`Recovery`.

    Raises:
        DatasetError: the file is missing, holds no whole sample, or is not a sysid dataset.
        OutputPathError: the output cannot be written (a directory, a missing folder, the input).
    """
    from sysid.atomic import check_output
    from sysid.dataset.mcap_io import write_dataset
    from sysid.dataset.mcap_reader import read_dataset
    from sysid.errors import DatasetWarning

    partial = Path(partial)
    out = check_output(default_recovered_path(partial) if output is None else output, inputs=(partial,),
                       example=default_recovered_path(partial).name)
    if not partial.is_file():
        raise DatasetError(f"{partial}: no such file; give the .partial file a killed recording left "
                           "(sysid record writes NAME.mcap.partial until it ends)")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", DatasetWarning)
        dataset = read_dataset(partial)
    notes = tuple(" ".join(str(w.message).split()) for w in caught if issubclass(w.category, DatasetWarning))
    for w in caught:  # anything else goes on as usual
        if not issubclass(w.category, DatasetWarning):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    write_dataset(dataset, out)
    return Recovery(source=partial, output=out, n_samples=dataset.n_samples, n_joints=dataset.n_joints,
                    duration_s=float(dataset.t[-1] - dataset.t[0]), truncated=bool(notes), notes=notes)
