"""The joint trajectory ``sysid excite`` designs and ``sysid record`` follows: one frozen record.

A :class:`Trajectory` holds samples ("knots") ``t`` with positions, velocities and
accelerations per named joint, SI units, samples along axis 0. The excitation stage builds one
from its Fourier series, the recorder replays one, and ``traj.csv`` stores one
(:mod:`sysid.model.trajectory_csv`, the only reader and writer of that file).

The simulated drivers need the reference at their own rate (1 kHz), finer than the knots, so
:meth:`Trajectory.sample` interpolates with quintic Hermite polynomials: each interval matches
q, dq and ddq at both knots, so the interpolated position, velocity and acceleration stay
consistent with one another (dq is the derivative of q, ddq of dq) and a trajectory sampled
from a polynomial of degree <= 5 is reproduced exactly.

:func:`as_trajectory` turns what a caller may hand the recorder — a :class:`Trajectory`, a
design that carries one (``ExcitationResult.trajectory``) or a ``traj.csv`` path — into the
record, so a design made in memory need not pass through a file.
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol, Union, runtime_checkable

import numpy as np

from sysid.errors import InputError

__all__ = ["Trajectory", "TrajectoryDesign", "TrajectoryLike", "as_trajectory"]


def _readonly(array: np.ndarray) -> np.ndarray:
    """A read-only float64 copy; a read-only float64 array that owns its data is kept as it is."""
    if isinstance(array, np.ndarray) and array.dtype == np.float64 and array.base is None \
            and not array.flags.writeable:
        return array
    array = np.array(array, dtype=float, copy=True)
    array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A joint trajectory given at knots.

    Attributes:
        t: (K,) knot times [s], strictly increasing, K >= 2.
        q: (K, n) positions [rad].
        dq: (K, n) velocities [rad/s].
        ddq: (K, n) accelerations [rad/s²].
        joints: n joint names, the column order of the arrays.
        source: where the trajectory came from (file path or generator), for metadata and messages.

    Raises:
        InputError: fewer than two knots, times not finite and strictly increasing, shapes that
            do not match the joints, duplicate or missing joint names, or non-finite values.
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    joints: tuple[str, ...]
    source: str = ""

    def __post_init__(self) -> None:
        joints = tuple(self.joints)
        where = f"trajectory {self.source}".rstrip()
        if not joints or len(set(joints)) != len(joints):
            raise InputError(f"{where}: expected unique joint names, got {list(joints)}; name each joint once")
        t = np.asarray(self.t, dtype=float)
        if t.ndim != 1 or t.shape[0] < 2:
            raise InputError(
                f"{where}: expected at least 2 samples, got {t.shape[0] if t.ndim == 1 else t.shape}; "
                "give a longer trajectory (sysid excite writes one)"
            )
        shape = (t.shape[0], len(joints))
        for key in ("q", "dq", "ddq"):
            value = np.asarray(getattr(self, key), dtype=float)
            if value.shape != shape:
                raise InputError(f"{where}: {key} must have shape {shape} (samples, joints), got {value.shape}")
            if not np.isfinite(value).all():
                row = int(np.argwhere(~np.isfinite(value))[0][0])
                raise InputError(
                    f"{where}: non-finite {key} at sample {row} (t = {t[row]!r} s); repair or regenerate the trajectory"
                )
            object.__setattr__(self, key, _readonly(value))
        if not np.isfinite(t).all() or (np.diff(t) <= 0.0).any():
            raise InputError(f"{where}: times must be finite and strictly increasing; sort the rows and drop duplicates")
        object.__setattr__(self, "t", _readonly(t))
        object.__setattr__(self, "joints", joints)

    @property
    def n_samples(self) -> int:
        """Number of knots K."""
        return int(self.t.size)

    @property
    def n_joints(self) -> int:
        """Number of joints n."""
        return len(self.joints)

    @property
    def duration(self) -> float:
        """``t[-1] - t[0]`` [s]."""
        return float(self.t[-1] - self.t[0])

    @property
    def t0(self) -> float:
        """The first knot's time [s]."""
        return float(self.t[0])

    def blocks(self, knots: int = 4096) -> Iterator[Trajectory]:
        """The trajectory in blocks of at most ``knots + 1`` knots, each block after the first starting at
        the previous one's last knot (the interface of a file read block by block,
        :meth:`sysid.model.trajectory_stream.TrajectoryStream.blocks`)."""
        lo, last = 0, self.n_samples - 1
        while lo < last:
            hi = min(lo + max(1, int(knots)), last)
            yield Trajectory(self.t[lo:hi + 1], self.q[lo:hi + 1], self.dq[lo:hi + 1], self.ddq[lo:hi + 1],
                             self.joints, self.source)
            lo = hi

    def sampler(self) -> Trajectory:
        """What samples the trajectory at increasing times (:meth:`sample`): the trajectory itself, in
        memory (a file read block by block has its own, :meth:`sysid.model.trajectory_stream.TrajectoryStream.sampler`)."""
        return self

    def reorder(self, joints: Sequence[str]) -> Trajectory:
        """The same trajectory with columns in the given order (a permutation of ``joints``)."""
        if tuple(joints) == self.joints:
            return self
        cols = [self.joints.index(x) for x in joints]
        return Trajectory(self.t, self.q[:, cols], self.dq[:, cols], self.ddq[:, cols], tuple(joints), self.source)

    def with_source(self, source: str) -> Trajectory:
        """The same samples, described as coming from ``source`` (a file written from them, say)."""
        return Trajectory(self.t, self.q, self.dq, self.ddq, self.joints, source)

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Quintic Hermite interpolation of the trajectory.

        Args:
            t: (M,) times [s]; values outside ``[t[0], t[-1]]`` are clamped to the ends.

        Returns:
            q (M, n) [rad], dq (M, n) [rad/s], ddq (M, n) [rad/s²] at the given times.
        """
        t = np.clip(np.asarray(t, dtype=float), self.t[0], self.t[-1])
        i = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, self.t.shape[0] - 2)
        h = (self.t[i + 1] - self.t[i])[:, None]
        s = ((t - self.t[i]) / h[:, 0])[:, None]
        p0, p1 = self.q[i], self.q[i + 1]
        c1 = h * self.dq[i]
        c2 = 0.5 * h**2 * self.ddq[i]
        big_p = p1 - p0 - c1 - c2
        big_v = h * self.dq[i + 1] - c1 - 2.0 * c2
        big_a = h**2 * self.ddq[i + 1] - 2.0 * c2
        c3 = 10.0 * big_p - 4.0 * big_v + 0.5 * big_a
        c4 = -15.0 * big_p + 7.0 * big_v - big_a
        c5 = 6.0 * big_p - 3.0 * big_v + 0.5 * big_a
        q = p0 + s * (c1 + s * (c2 + s * (c3 + s * (c4 + s * c5))))
        dq = (c1 + s * (2.0 * c2 + s * (3.0 * c3 + s * (4.0 * c4 + s * 5.0 * c5)))) / h
        ddq = (2.0 * c2 + s * (6.0 * c3 + s * (12.0 * c4 + s * 20.0 * c5))) / h**2
        return q, dq, ddq


@runtime_checkable
class TrajectoryDesign(Protocol):
    """Anything that carries a designed trajectory (``sysid.excitation.ExcitationResult`` does)."""

    @property
    def trajectory(self) -> Trajectory:
        """The sampled design."""
        ...  # pragma: no cover


#: What the recorder accepts as its reference: the record, a design holding one, or a traj.csv path.
TrajectoryLike = Union[Trajectory, TrajectoryDesign, str, os.PathLike]


def as_trajectory(value: TrajectoryLike) -> Trajectory:
    """The :class:`Trajectory` of a record, a design or a ``traj.csv`` path (read with :func:`read_trajectory`).

    Raises:
        InputError: the value is none of these, or the file is not a valid trajectory CSV.
    """
    if isinstance(value, Trajectory):
        return value
    if isinstance(value, (str, os.PathLike)):
        from sysid.model.trajectory_csv import read_trajectory

        return read_trajectory(Path(value))
    inner = getattr(value, "trajectory", None)
    if isinstance(inner, Trajectory):
        return inner
    raise InputError(f"expected a trajectory: a Trajectory, an excitation design (sysid.excitation.excite) or a "
                     f"traj.csv path; got {type(value).__name__}")
