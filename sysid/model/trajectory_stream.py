"""A trajectory CSV that is never held whole: scanned once, then read and sampled block by block.

``sysid record`` of a long design at 1 kHz needs, at any tick, only the two knots around it; a
600 s, 12-joint design at 100 Hz is 18 MB of knots (and twice that while it is parsed), the
recorder's whole growth with the duration. :func:`scan_trajectory` reads the file through once
(every check :func:`sysid.model.trajectory_csv.read_trajectory` makes), keeping only its
summary; :meth:`TrajectoryStream.blocks` reads it again for block-wise checks, and
:meth:`TrajectoryStream.sampler` samples it at increasing times holding a few blocks. The
samples are the whole trajectory's, bit for bit (:class:`Sampler`).
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sysid.errors import InputError
from sysid.model.trajectory import Trajectory
from sysid.model.trajectory_csv import BLOCK_KNOTS, iter_trajectory_blocks

__all__ = ["Sampler", "TrajectoryStream", "scan_trajectory"]


@dataclass(frozen=True)
class TrajectoryStream:
    """A trajectory CSV's summary, and its knots on demand.

    Attributes:
        path: the CSV file.
        joints: the joint order blocks are given in (the file's, or a robot's after :meth:`reorder`).
        t0: first knot time [s]; t_end: last knot time [s].
        n_samples: knots in the file (>= 2), as :attr:`Trajectory.n_samples` counts them.
        file_joints: the joints in the order of their first column in the file.
        knots: new knots per block read.
    """

    path: Path
    joints: tuple[str, ...]
    t0: float
    t_end: float
    n_samples: int
    file_joints: tuple[str, ...]
    knots: int = BLOCK_KNOTS

    def __post_init__(self) -> None:
        if sorted(self.joints) != sorted(self.file_joints):
            raise InputError(f"{self.path}: joints {list(self.joints)} are not a permutation of the file's "
                             f"{list(self.file_joints)}")
        if not (self.n_samples >= 2 and self.t_end > self.t0):
            raise InputError(f"{self.path}: expected at least 2 knots over a positive span, got {self.n_samples} "
                             f"over [{self.t0!r}, {self.t_end!r}] s")

    @property
    def source(self) -> str:
        """The file, as :attr:`Trajectory.source` names it."""
        return str(self.path)

    @property
    def duration(self) -> float:
        """``t_end - t0`` [s]."""
        return float(self.t_end - self.t0)

    def reorder(self, joints: Sequence[str]) -> TrajectoryStream:
        """The same file, its blocks' columns in the given order (a permutation of the joints)."""
        return TrajectoryStream(self.path, tuple(joints), self.t0, self.t_end, self.n_samples, self.file_joints,
                                self.knots)

    def blocks(self) -> Iterator[Trajectory]:
        """The knots block by block, each block after the first starting at the previous one's last knot."""
        for block in iter_trajectory_blocks(self.path, self.knots):
            yield block.reorder(self.joints)

    def sampler(self) -> Sampler:
        """A :class:`Sampler` over this file's knots, from its start."""
        return Sampler(self.blocks())


def scan_trajectory(path: str | os.PathLike[str], knots: int | None = None) -> TrajectoryStream:
    """Read a trajectory CSV through once, checking it, and keep its summary.

    Args:
        path: the CSV file.
        knots: new knots per block of the later reads (default
            :data:`sysid.model.trajectory_csv.BLOCK_KNOTS`).

    Raises:
        InputError: the file is not a valid trajectory (as :func:`sysid.model.trajectory_csv.read_trajectory`).
    """
    from sysid.model import trajectory_csv

    path, knots = Path(path), trajectory_csv.BLOCK_KNOTS if knots is None else int(knots)
    t0 = t_end = None
    count, joints = 0, ()
    for block in iter_trajectory_blocks(path, knots):
        if t0 is None:
            t0, joints, count = float(block.t[0]), block.joints, 1
        t_end = float(block.t[-1])
        count += block.n_samples - 1
    return TrajectoryStream(path, tuple(joints), float(t0), float(t_end), count, tuple(joints), int(knots))


class Sampler:
    """Quintic Hermite samples of a trajectory given block by block, at non-decreasing times.

    It holds the blocks spanning the times asked for, plus the one after: a time equal to a
    block's last knot is sampled from the next block (where that knot starts an interval), as
    :meth:`Trajectory.sample` of the whole trajectory does, so the numbers are the same bits.
    Times before the first knot or after the last are clamped, as there.
    """

    def __init__(self, blocks: Iterator[Trajectory]) -> None:
        self._blocks = blocks
        first = next(blocks, None)
        if first is None:
            raise InputError("trajectory sampler: no knots")
        self._held: list[Trajectory] = [first]
        self._done = False
        self._floor = float(first.t[0])

    @property
    def start(self) -> float:
        """The first knot's time [s]."""
        return self._floor

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q (M, n) [rad], dq [rad/s], ddq [rad/s²] at times t (M,) [s], never earlier than a previous call's.

        Raises:
            InputError: a time before the earliest knot still held (times went backwards).
        """
        t = np.asarray(t, dtype=float)
        if t.size == 0:
            n = self._held[0].n_joints
            return np.empty((0, n)), np.empty((0, n)), np.empty((0, n))
        lo, hi = float(t.min()), float(t.max())
        while not self._done and self._held[-1].t[-1] <= hi:
            block = next(self._blocks, None)
            if block is None:
                self._done = True
            else:
                self._held.append(block)
        while len(self._held) > 1 and self._held[0].t[-1] <= lo:
            self._held.pop(0)
        if lo < self._held[0].t[0] and self._held[0].t[0] > self._floor:
            raise InputError(f"trajectory sampler: time {lo!r} s is before the knots still held "
                             f"(from {float(self._held[0].t[0])!r} s); sample at non-decreasing times")
        window = self._held[0] if len(self._held) == 1 else _joined(self._held)
        return window.sample(t)


def _joined(blocks: list[Trajectory]) -> Trajectory:
    """Consecutive blocks (each starting at the previous one's last knot) as one trajectory."""
    cut = [slice(None)] + [slice(1, None)] * (len(blocks) - 1)
    stack = {k: np.concatenate([getattr(b, k)[c] for b, c in zip(blocks, cut)]) for k in ("t", "q", "dq", "ddq")}
    return Trajectory(stack["t"], stack["q"], stack["dq"], stack["ddq"], blocks[0].joints, blocks[0].source)
