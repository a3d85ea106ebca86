"""Minimum-jerk motion (seed 001, §2.1.2): the report's ``minjerkstep`` and the closed form.

The report drives the tool along a minimum-jerk path, one control period at a time, with
``[x_next, xd_next, xdd_next, tmove_next] = minjerkstep(x, xd, xdd, goal, tmove, dt)``
(after Hoff & Arbib). Each step fits the quintic that leaves the current state
``(x, ẋ, ẍ)`` and arrives at ``goal`` at rest (ẋ = ẍ = 0) after the remaining time
``tmove``, evaluates it at ``dt``, and returns the remaining time ``tmove − dt``. Started at
rest, the steps sample the classic profile exactly::

    x(t) = x_0 + D (10 τ³ − 15 τ⁴ + 6 τ⁵),   τ = t / T,   D = goal − x_0

whose velocity peaks at τ = ½ with ``1.875 D / T`` (:data:`MINJERK_PEAK_VELOCITY_FACTOR`).
Re-planning at every step lets the goal change during the motion.
"""

from __future__ import annotations

import math

import numpy as np

from sysid.errors import InputError

__all__ = ["MINJERK_PEAK_VELOCITY_FACTOR", "minjerk_step", "minjerk_profile"]

#: Peak speed of a rest-to-rest minimum-jerk move, in units of distance / duration (15/8).
MINJERK_PEAK_VELOCITY_FACTOR: float = 1.875


def _state(value: np.ndarray | float, what: str) -> np.ndarray:
    arr = np.array(value, dtype=float)
    if not np.isfinite(arr).all():
        raise InputError(f"minimum jerk: {what} must be finite, got {arr.tolist()}")
    return arr


def minjerk_step(
    x: np.ndarray | float, xd: np.ndarray | float, xdd: np.ndarray | float, goal: np.ndarray | float,
    tmove: float, dt: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """One control period of a minimum-jerk move (the report's ``minjerkstep``).

    Args:
        x: position now, any shape (e.g. (3,) [m]); each element moves independently.
        xd: velocity now, same shape [unit/s].
        xdd: acceleration now, same shape [unit/s²].
        goal: target position, same shape.
        tmove: time left to reach the goal [s]; <= dt means "arrive now".
        dt: control period [s], > 0 (8 ms in the report).

    Returns:
        ``(x_next, xd_next, xdd_next, tmove_next)``: the state ``dt`` later and the time left
        ``max(tmove − dt, 0)``. Once ``tmove <= dt`` the state is the goal at rest.
    """
    if not (math.isfinite(dt) and dt > 0.0):
        raise InputError(f"minimum jerk: expected a period dt > 0 s, got {dt!r}")
    if not math.isfinite(tmove):
        raise InputError(f"minimum jerk: expected a finite remaining time tmove [s], got {tmove!r}")
    x0, v0, a0, xf = (_state(v, w) for v, w in ((x, "x"), (xd, "xd"), (xdd, "xdd"), (goal, "goal")))
    try:
        x0, v0, a0, xf = np.broadcast_arrays(x0, v0, a0, xf)
    except ValueError:
        raise InputError(f"minimum jerk: x, xd, xdd and goal must have one shape, got {x0.shape}, {v0.shape}, "
                         f"{a0.shape}, {xf.shape}") from None
    if tmove <= dt:
        return xf.copy(), np.zeros_like(xf), np.zeros_like(xf), 0.0
    T = float(tmove)
    # quintic c0 + c1 s + ... + c5 s^5 on s in [0, T], boundary (x0, v0, a0) -> (xf, 0, 0)
    d = xf - x0
    c3 = (10.0 * d - 6.0 * v0 * T - 1.5 * a0 * T**2) / T**3
    c4 = (-15.0 * d + 8.0 * v0 * T + 1.5 * a0 * T**2) / T**4
    c5 = (6.0 * d - 3.0 * v0 * T - 0.5 * a0 * T**2) / T**5
    s = float(dt)
    x1 = x0 + v0 * s + 0.5 * a0 * s**2 + c3 * s**3 + c4 * s**4 + c5 * s**5
    v1 = v0 + a0 * s + 3.0 * c3 * s**2 + 4.0 * c4 * s**3 + 5.0 * c5 * s**4
    a1 = a0 + 6.0 * c3 * s + 12.0 * c4 * s**2 + 20.0 * c5 * s**3
    return x1, v1, a1, T - s


def minjerk_profile(
    start: np.ndarray | float, goal: np.ndarray | float, duration: float, t: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The rest-to-rest minimum-jerk profile in closed form.

    Args:
        start: start position, shape (m,) or scalar.
        goal: goal position, same shape.
        duration: T [s], > 0.
        t: (N,) times [s]; before 0 the start, after T the goal.

    Returns:
        ``(x, xd, xdd)``, each (N, m) (or (N,) for scalars): position, velocity [unit/s],
        acceleration [unit/s²].
    """
    if not (math.isfinite(duration) and duration > 0.0):
        raise InputError(f"minimum jerk: expected a duration T > 0 s, got {duration!r}")
    x0, xf = _state(start, "start"), _state(goal, "goal")
    tau = np.clip(np.asarray(t, dtype=float) / duration, 0.0, 1.0)[:, None] if x0.ndim else \
        np.clip(np.asarray(t, dtype=float) / duration, 0.0, 1.0)
    d = xf - x0
    pos = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    vel = (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / duration
    acc = (60 * tau - 180 * tau**2 + 120 * tau**3) / duration**2
    return x0 + d * pos, d * vel, d * acc
