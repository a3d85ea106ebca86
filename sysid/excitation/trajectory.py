"""Sampling a design's windowed Fourier series into the :class:`~sysid.model.trajectory.Trajectory`
that ``sysid excite`` exports and ``sysid record`` replays (the record lives in :mod:`sysid.model`)."""

from __future__ import annotations

import numpy as np

from sysid.errors import InputError
from sysid.excitation.fourier import FourierSeries
from sysid.excitation.window import Timing, trajectory_basis
from sysid.model.trajectory import Trajectory

__all__ = ["build_trajectory", "at_rows"]


def build_trajectory(series: FourierSeries, timing: Timing, joints: tuple[str, ...],
                     rows: np.ndarray | None = None) -> Trajectory:
    """Sample the windowed series (see :mod:`sysid.excitation.window`) on the timing's grid.

    Args:
        series: the Fourier series of n joints.
        timing: time layout; its ω_f must be the series'.
        joints: the n joint names.
        rows: only these samples of the grid (:func:`sysid.excitation.window.check_rows`); None: all.

    Returns:
        The trajectory, ``timing.n_samples`` samples at ``timing.rate`` (or the ``rows`` of them).
    """
    if abs(series.omega_f - timing.omega_f) > 1e-12 * timing.omega_f:
        raise InputError(f"series omega_f {series.omega_f:g} rad/s differs from the timing's {timing.omega_f:g} rad/s")
    if len(joints) != series.n_joints:
        raise InputError(f"{len(joints)} joint names for a series of {series.n_joints} joints")
    t = timing.times() if rows is None else timing.times()[rows]
    bq, bdq, bddq = trajectory_basis(timing, series.n_harmonics, t)
    c = series.vector().T  # (2N + 1, n)
    return Trajectory(t, bq @ c, bdq @ c, bddq @ c, tuple(joints))


def at_rows(trajectory: Trajectory, rows: np.ndarray | None) -> Trajectory:
    """The samples ``rows`` of a trajectory (a design's check grid), or the trajectory itself for None."""
    if rows is None:
        return trajectory
    return Trajectory(trajectory.t[rows], trajectory.q[rows], trajectory.dq[rows], trajectory.ddq[rows],
                      trajectory.joints, trajectory.source)
