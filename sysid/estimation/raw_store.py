"""A training log's samples, decoded once, for the passes that choose the fit's options.

Choosing the cut-off and prior passes over the data once per candidate, then once more for the fit
itself. Decoding a dataset MCAP file costs a good part of a pass (a 60 s, 1 kHz, 12-joint log:
0.3 s of CPU), so the file is decoded once, in byte spans on every worker
(:meth:`sysid.estimation.passes.Passes.store`, each span into a store of its own, joined with
:meth:`RawStore.extend`), and every pass reads the samples back from a :class:`RawStore`: the
identified joints' time, position, velocity and torque, as float64 rows in an unnamed temporary
file (removed by the kernel when it is closed, or when the process dies). Memory does not grow
with the log (the file lives in the page cache and on disk, about 1 GB per hour of a 12-joint,
1 kHz log), rows are read back with ``pread`` (forked candidate workers share the file), and the
values are the very bits the file held: a pass over the store gives the numbers a pass over the
file gives.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from sysid.errors import DatasetError, InputError

__all__ = ["RawBlock", "RawStore"]


@dataclass(frozen=True)
class RawBlock:
    """Consecutive samples of the identified joints (what a pass reads of a dataset block).

    Attributes:
        t: (M,) times [s].
        q: (M, n) positions [rad]; dq: (M, n) velocities [rad/s]; tau: (M, n) torque [N·m].
        names: the n joint names, in column order.
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    tau: np.ndarray
    names: tuple[str, ...]

    def __post_init__(self) -> None:
        m, n = self.t.shape[0], len(self.names)
        for name in ("q", "dq", "tau"):
            if getattr(self, name).shape != (m, n):
                raise InputError(f"RawBlock.{name}: expected shape {(m, n)}, got {getattr(self, name).shape}")

    @property
    def n_samples(self) -> int:
        """Number of samples M."""
        return int(self.t.shape[0])


class RawStore:
    """The rows ``[t, q(n), dq(n), tau(n)]`` of one log in a temporary file, appended block by block.

    Args:
        names: the identified joints, in the column order of every block appended.
    """

    def __init__(self, names: Sequence[str]) -> None:
        self.names = tuple(names)
        self.width = 1 + 3 * len(self.names)
        self.n_samples = 0
        self._file = tempfile.TemporaryFile(prefix="sysid-fit-")

    def append(self, block) -> None:
        """Add a block's samples (any object with ``t``, ``q``, ``dq``, ``tau`` in :attr:`names` order)."""
        m, n = len(block.t), len(self.names)
        if m == 0:
            return
        rows = np.empty((m, self.width))
        rows[:, 0] = block.t
        rows[:, 1:1 + n] = block.q
        rows[:, 1 + n:1 + 2 * n] = block.dq
        rows[:, 1 + 2 * n:] = block.tau
        self._file.write(rows.tobytes())
        self.n_samples += m

    def fill(self, blocks: Iterable) -> RawStore:
        """Append every block, then make the rows readable; returns the store."""
        try:
            for block in blocks:
                self.append(block)
            self._file.flush()
        except OSError as exc:
            raise DatasetError(f"temporary copy of the log: {exc.strerror}; free disk space in "
                               f"{tempfile.gettempdir()} (or set TMPDIR) and fit again") from None
        return self

    def clear(self) -> None:
        """Drop every row (the file emptied), for a fill that starts again."""
        self._file.seek(0)
        self._file.truncate()
        self.n_samples = 0

    def extend(self, other: RawStore) -> None:
        """Append ``other``'s rows (the same joints) after this store's, copied file to file.

        Raises:
            InputError: ``other`` holds other joints.
            DatasetError: the copy failed (a full disk).
        """
        if other.names != self.names:
            raise InputError(f"RawStore.extend: this store holds {self.names}, the other {other.names}")
        size, done = other.n_samples * self.width * 8, 0
        try:
            self._file.flush()
            out = self._file.fileno()
            os.lseek(out, 0, os.SEEK_END)
            while done < size:
                chunk = os.pread(other._file.fileno(), min(size - done, 1 << 23), done)
                if not chunk:
                    raise OSError(0, "the other store's file ended early")
                os.write(out, chunk)
                done += len(chunk)
        except OSError as exc:
            raise DatasetError(f"temporary copy of the log: {exc.strerror}; free disk space in "
                               f"{tempfile.gettempdir()} (or set TMPDIR) and fit again") from None
        self.n_samples += other.n_samples

    def rows(self, lo: int, hi: int) -> RawBlock:
        """Samples ``[lo, hi)`` (clipped to the log).

        Raises:
            DatasetError: the temporary file lost rows (the disk was full when it was written).
        """
        lo, hi = max(0, int(lo)), min(self.n_samples, int(hi))
        size = max(0, hi - lo) * self.width * 8
        raw = os.pread(self._file.fileno(), size, lo * self.width * 8) if size else b""
        if len(raw) != size:
            raise DatasetError(f"temporary copy of the log: read {len(raw)} of {size} bytes; free disk space in "
                               f"{tempfile.gettempdir()} (or set TMPDIR) and fit again")
        table = np.frombuffer(raw, dtype=float).reshape(-1, self.width)
        n = len(self.names)
        return RawBlock(np.ascontiguousarray(table[:, 0]), np.ascontiguousarray(table[:, 1:1 + n]),
                        np.ascontiguousarray(table[:, 1 + n:1 + 2 * n]), np.ascontiguousarray(table[:, 1 + 2 * n:]),
                        self.names)

    def blocks(self, size: int) -> Iterator[RawBlock]:
        """The whole log as consecutive blocks of at most ``size`` samples."""
        for lo in range(0, self.n_samples, int(size)):
            yield self.rows(lo, lo + int(size))

    def close(self) -> None:
        """Remove the temporary file."""
        self._file.close()

    def __enter__(self) -> RawStore:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
