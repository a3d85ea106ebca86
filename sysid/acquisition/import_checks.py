"""What an imported log must look like before anything is written: plausibility and stale rows.

A wrong unit or a wrong column does not make a log unreadable: it makes a fit that exits 0
with nonsense. These checks run on every stream an importer hands to
:func:`sysid.acquisition.resample.resample_streams` (CSV and ROS 2 bag alike), after
non-finite rows are handled, and each failure is one line naming the column, the row and the
likely cause:

* any value beyond ``1e6`` in magnitude (SI units): a corrupt value or a wrong unit;
* a position beyond ``±4π`` rad: degrees in a radian column;
* a position jumping by more than ``π`` between consecutive samples: an angle wrapped at
  ``±π`` (unwrap it) or degrees;
* a logged velocity whose integral spans more than 10 times (or less than a tenth of) the
  position's own excursion: deg/s in a rad/s column, motor-side velocity, or the wrong column.

Stale rows (:func:`stale_positions`) are samples whose positions repeat the previous
sample's exactly, in every joint, while the arm moves: the controller re-sent an old
position under a new time stamp. Kept, they put a zero step then a double step into the
position, which differentiation turns into spikes of q̈. "Moving" means that the joint's
expected displacement over the step (logged speed × step, or the mean speed across the run
of repeats without a logged velocity) exceeds ten times the position column's resolution
(its smallest non-zero step). An arm at rest repeats its positions too, with (near) zero
velocity: those rows are kept.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from sysid.errors import DatasetError

__all__ = ["MAX_ABS_VALUE", "MAX_POSITION_RAD", "MAX_JUMP_RAD", "VELOCITY_RATIO", "check_plausible",
           "constant_columns", "refill_stale", "stale_positions"]

MAX_ABS_VALUE = 1e6
"""Largest magnitude accepted in any channel (SI units)."""
MAX_POSITION_RAD = 4.0 * math.pi
"""Largest joint position magnitude accepted [rad] (two turns either way)."""
MAX_JUMP_RAD = math.pi
"""Largest position change accepted between consecutive samples [rad]."""
VELOCITY_RATIO = 10.0
"""Logged velocity against the position's derivative: accepted within this factor either way."""
_MIN_EXCURSION_RAD = 1e-2  # the velocity check needs a joint that visibly moves
_STALE_FACTOR = 10.0  # expected displacement over resolution above which a repeat is stale

Where = Callable[[int], str]


def _fail(where: Where, row: int, column: str, what: str, cause: str) -> DatasetError:
    return DatasetError(f"{where(row)}: {column} {what}; {cause}")


def check_plausible(t_ns: np.ndarray, channels: dict[str, np.ndarray], where: Where,
                    column: Callable[[str, int], str]) -> None:
    """Raise a one-line error for the first implausible value (see the module docstring).

    Args:
        t_ns: (N,) int64 sample times [ns], increasing.
        channels: channel -> (N, n) float64 values [SI] (``q``, optionally ``dq``, ``current``, ``tau``).
        where: sample index -> "<file> line <row>" for messages.
        column: (channel, joint index) -> description of the source column.

    Raises:
        DatasetError: a value beyond 1e6, a position beyond ±4π or jumping by more than π, or
            a velocity inconsistent with the position by more than a factor of 10.
    """
    for name, values in channels.items():
        big = np.abs(values) > MAX_ABS_VALUE
        if big.any():
            i, j = np.argwhere(big)[0]
            raise _fail(where, int(i), column(name, int(j)), f"is {values[i, j]:.6g}, beyond ±{MAX_ABS_VALUE:g}",
                        "a corrupt value or a wrong unit (counts, mA as A?); repair the log or fix the unit flag")
    q = channels.get("q")
    if q is None:
        return
    out = np.abs(q) > MAX_POSITION_RAD
    if out.any():
        i, j = np.argwhere(out)[0]
        raise _fail(where, int(i), column("q", int(j)), f"is {q[i, j]:.6g} rad, beyond ±4π",
                    "degrees in a radian column? pass --angle-unit deg, or fix the column mapping")
    if len(q) > 1:
        jump = np.abs(np.diff(q, axis=0)) > MAX_JUMP_RAD
        if jump.any():
            i, j = np.argwhere(jump)[0]
            raise _fail(where, int(i) + 1, column("q", int(j)),
                        f"jumps by {q[i + 1, j] - q[i, j]:.6g} rad from the previous sample (more than π)",
                        "an angle wrapped at ±π (unwrap the log) or degrees in a radian column?")
    dq = channels.get("dq")
    if dq is None or len(q) < 3:
        return
    t = (t_ns - t_ns[0]) * 1e-9
    steps = np.diff(t)[:, None]
    integral = np.concatenate([np.zeros((1, dq.shape[1])), np.cumsum(0.5 * (dq[1:] + dq[:-1]) * steps, axis=0)])
    for j in range(q.shape[1]):
        moved = float(np.std(q[:, j]))
        if moved < _MIN_EXCURSION_RAD:
            continue
        ratio = float(np.std(integral[:, j])) / moved
        if 1.0 / VELOCITY_RATIO <= ratio <= VELOCITY_RATIO:
            continue
        i = int(np.argmax(np.abs(dq[:, j])))
        if abs(ratio / math.degrees(1.0) - 1.0) < 0.2:
            cause = "degrees/s in a rad/s column? pass --angle-unit deg for both, or convert the velocity"
        elif ratio > 1.0:
            cause = "a motor-side velocity (times the gear ratio), another unit (rpm?) or the wrong column?"
        else:
            cause = "the wrong column, or a velocity in other units? fix the column mapping or derive it (--velocity '')"
        raise _fail(where, i, column("dq", j), f"is {ratio:.3g} times the derivative of {column('q', j)} "
                    f"(its integral spans {ratio:.3g}x the position's excursion)", cause)


def stale_positions(t_ns: np.ndarray, q: np.ndarray, dq: np.ndarray | None) -> np.ndarray:
    """(N,) bool: samples whose positions repeat the previous sample's while the arm moves.

    Args:
        t_ns: (N,) int64 increasing sample times [ns].
        q: (N, n) positions [rad].
        dq: (N, n) logged velocities [rad/s], or None.
    """
    n = len(q)
    stale = np.zeros(n, dtype=bool)
    if n < 3:
        return stale
    step = np.abs(np.diff(q, axis=0))
    same = (step == 0.0).all(axis=1)  # (N-1,): sample i+1 repeats sample i
    if not same.any():
        return stale
    nonzero = np.where(step > 0.0, step, np.inf)
    resolution = np.min(nonzero, axis=0)  # (n,) smallest non-zero step per joint
    resolution = np.where(np.isfinite(resolution), resolution, np.inf)
    dt = np.diff(t_ns) * 1e-9
    if dq is not None:
        expected = np.abs(dq[1:]) * dt[:, None]  # (N-1, n) displacement the logged speed asks for
        stale[1:] = same & (expected > _STALE_FACTOR * resolution).any(axis=1)
        return stale
    idx = np.flatnonzero(same) + 1  # samples repeating their predecessor
    starts = idx[np.concatenate([[True], np.diff(idx) > 1])]
    ends = idx[np.concatenate([np.diff(idx) > 1, [True]])]
    for a, b in zip(starts, ends):
        if b + 1 >= n:
            continue  # a run at the end: nothing after it tells whether the arm moved
        span = (t_ns[b + 1] - t_ns[a - 1]) * 1e-9
        speed = np.abs(q[b + 1] - q[a - 1]) / span
        if (speed * dt[a - 1] > _STALE_FACTOR * resolution).any():
            stale[a:b + 1] = True
    return stale


def refill_stale(t_ns: np.ndarray, q: np.ndarray, stale: np.ndarray, how: str = "cubic") -> np.ndarray:
    """q (N, n) with the stale rows interpolated from the fresh ones (rows outside the fresh span held).

    Args:
        t_ns: (N,) int64 increasing times [ns]; q: (N, n) positions; stale: (N,) bool.
        how: ``cubic`` (not-a-knot spline through the fresh rows, with at least 4) or ``linear``.
    """
    fresh = ~stale
    x = (t_ns - t_ns[0]) * 1e-9
    out = q.copy()
    inside = stale & (x > x[fresh][0]) & (x < x[fresh][-1])
    if how == "cubic" and fresh.sum() >= 4:
        from scipy.interpolate import CubicSpline  # only when something is interpolated

        out[inside] = CubicSpline(x[fresh], q[fresh], axis=0, bc_type="not-a-knot")(x[inside])
    else:
        out[inside] = np.column_stack([np.interp(x[inside], x[fresh], q[fresh, j]) for j in range(q.shape[1])])
    return out


def constant_columns(channels: dict[str, np.ndarray], column: Callable[[str, int], str]) -> list[str]:
    """One note per column that holds a single value over the whole log (a dead sensor, an
    unplugged channel, a locked joint), for the user to judge; nothing is refused.

    Args:
        channels: channel -> (N, n) values; column: (channel, joint index) -> description.
    """
    notes = []
    for name, values in channels.items():
        if len(values) < 2:
            continue
        flat = np.flatnonzero((values == values[0]).all(axis=0))
        for j in flat:
            notes.append(f"{column(name, int(j))} is {values[0, j]:.6g} in every sample: a dead sensor or an "
                         "unused channel? a fit on it cannot identify what it should measure")
    return notes
