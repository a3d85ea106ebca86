"""The sampled joint trajectory that ``sysid excite`` exports and ``sysid record`` replays."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sysid.errors import InputError
from sysid.excitation.fourier import FourierSeries
from sysid.excitation.window import Timing, trajectory_basis

__all__ = ["Trajectory", "build_trajectory"]


def _frozen(array: np.ndarray) -> np.ndarray:
    out = np.array(array, dtype=float, copy=True)
    out.setflags(write=False)
    return out


@dataclass(frozen=True)
class Trajectory:
    """Joint positions, velocities and accelerations on a time grid, SI units.

    Attributes:
        joints: joint names, one per column.
        t: (M,) strictly increasing sample times [s].
        q: (M, n) positions [rad].
        dq: (M, n) velocities [rad/s].
        ddq: (M, n) accelerations [rad/s²].
    """

    joints: tuple[str, ...]
    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray

    def __post_init__(self) -> None:
        joints = tuple(self.joints)
        n = len(joints)
        if n == 0 or len(set(joints)) != n:
            raise InputError(f"a trajectory needs unique joint names, got {list(joints)}")
        t = np.asarray(self.t, dtype=float)
        if t.ndim != 1 or t.size < 2 or not np.all(np.diff(t) > 0):
            raise InputError(f"t must be (M,) with M >= 2 strictly increasing times [s], got shape {t.shape}")
        for name in ("q", "dq", "ddq"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != (t.size, n):
                raise InputError(f"{name} must have shape ({t.size}, {n}) (samples, joints), got {value.shape}")
            if not np.all(np.isfinite(value)):
                raise InputError(f"{name} holds non-finite values; every sample must be a finite number")
            object.__setattr__(self, name, _frozen(value))
        object.__setattr__(self, "joints", joints)
        object.__setattr__(self, "t", _frozen(t))

    @property
    def n_samples(self) -> int:
        """Number of samples M."""
        return self.t.size

    @property
    def n_joints(self) -> int:
        """Number of joints n."""
        return len(self.joints)

    @property
    def duration(self) -> float:
        """Last minus first sample time [s]."""
        return float(self.t[-1] - self.t[0])

    def columns(self) -> list[str]:
        """CSV header: ``t, <joint>.q, <joint>.dq, <joint>.ddq`` per joint."""
        return ["t"] + [f"{j}.{k}" for j in self.joints for k in ("q", "dq", "ddq")]

    def table(self) -> np.ndarray:
        """The CSV body, shape (M, 1 + 3n), columns as :meth:`columns`."""
        parts = [self.t[:, None]]
        for i in range(self.n_joints):
            parts.extend([self.q[:, i: i + 1], self.dq[:, i: i + 1], self.ddq[:, i: i + 1]])
        return np.hstack(parts)

    @classmethod
    def from_table(cls, header: list[str], table: np.ndarray, where: str = "trajectory") -> Trajectory:
        """The inverse of :meth:`columns`/:meth:`table`.

        Raises:
            InputError: the header is not ``t, <joint>.q, <joint>.dq, <joint>.ddq ...``.
        """
        table = np.atleast_2d(np.asarray(table, dtype=float))
        bad = (not header or header[0] != "t" or (len(header) - 1) % 3 != 0 or table.shape[1] != len(header))
        joints = []
        if not bad:
            for k in range(1, len(header), 3):
                name = header[k].rsplit(".", 1)[0]
                if header[k: k + 3] != [f"{name}.q", f"{name}.dq", f"{name}.ddq"]:
                    bad = True
                    break
                joints.append(name)
        if bad:
            raise InputError(f"{where}: header must be 't, <joint>.q, <joint>.dq, <joint>.ddq, ...', got {header[:7]}")
        return cls(tuple(joints), table[:, 0], table[:, 1::3], table[:, 2::3], table[:, 3::3])


def build_trajectory(series: FourierSeries, timing: Timing, joints: tuple[str, ...]) -> Trajectory:
    """Sample the windowed series (see :mod:`sysid.excitation.window`) on the timing's grid.

    Args:
        series: the Fourier series of n joints.
        timing: time layout; its ω_f must be the series'.
        joints: the n joint names.

    Returns:
        The trajectory, ``timing.n_samples`` samples at ``timing.rate``.
    """
    if abs(series.omega_f - timing.omega_f) > 1e-12 * timing.omega_f:
        raise InputError(f"series omega_f {series.omega_f:g} rad/s differs from the timing's {timing.omega_f:g} rad/s")
    if len(joints) != series.n_joints:
        raise InputError(f"{len(joints)} joint names for a series of {series.n_joints} joints")
    t = timing.times()
    bq, bdq, bddq = trajectory_basis(timing, series.n_harmonics, t)
    c = series.vector().T  # (2N + 1, n)
    return Trajectory(tuple(joints), t, bq @ c, bdq @ c, bddq @ c)
