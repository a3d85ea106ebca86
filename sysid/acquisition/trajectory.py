"""The commanded joint trajectory a recording follows, and a smooth test trajectory.

A :class:`Trajectory` is what ``sysid excite`` writes (``traj.csv``, see
:mod:`sysid.acquisition.trajectory_csv`): knots ``t`` with positions, velocities and
accelerations per joint. The simulated drivers need the reference at their own rate (1 kHz),
finer than the knots, so :meth:`Trajectory.sample` interpolates with quintic Hermite
polynomials: each interval matches q, dq and ddq at both knots, so the interpolated
position, velocity and acceleration stay consistent with one another (dq is the derivative
of q, ddq of dq) and a trajectory sampled from a polynomial of degree <= 5 is reproduced
exactly.

:func:`sine_trajectory` builds a smooth multi-sine that starts and ends at rest inside the
robot's limits: the test trajectory of the acquisition tests and a quick input for
``sysid record`` before ``sysid excite`` exists for a robot.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sysid.errors import InputError
from sysid.model.robot import RobotSpec

__all__ = ["Trajectory", "sine_trajectory"]


def _readonly(array: np.ndarray) -> np.ndarray:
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
        names: n joint names, the column order of the arrays.
        source: where the trajectory came from (file path or generator), for metadata.

    Raises:
        InputError: fewer than two knots, times not strictly increasing, shapes that do not
            match the names, duplicate names, or non-finite values.
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    names: tuple[str, ...]
    source: str = ""

    def __post_init__(self) -> None:
        names = tuple(self.names)
        if not names or len(set(names)) != len(names):
            raise InputError(f"trajectory: expected unique joint names, got {list(names)}; name each joint once")
        t = np.asarray(self.t, dtype=float)
        if t.ndim != 1 or t.shape[0] < 2:
            raise InputError(
                f"trajectory {self.source}: expected at least 2 samples, got "
                f"{t.shape[0] if t.ndim == 1 else t.shape}; "
                "give a longer trajectory (sysid excite writes one)"
            )
        shape = (t.shape[0], len(names))
        for key in ("q", "dq", "ddq"):
            value = np.asarray(getattr(self, key), dtype=float)
            if value.shape != shape:
                raise InputError(f"trajectory: {key} must have shape {shape} (samples, joints), got {value.shape}")
            if not np.isfinite(value).all():
                row = int(np.argwhere(~np.isfinite(value))[0][0])
                raise InputError(
                    f"trajectory {self.source}: non-finite {key} at sample {row} (t = {t[row]!r} s); "
                    "repair or regenerate the trajectory"
                )
            object.__setattr__(self, key, _readonly(value))
        if not np.isfinite(t).all() or (np.diff(t) <= 0.0).any():
            raise InputError(
                f"trajectory {self.source}: times must be finite and strictly increasing; "
                "sort the rows and drop duplicates"
            )
        object.__setattr__(self, "t", _readonly(t))
        object.__setattr__(self, "names", names)

    @property
    def n_joints(self) -> int:
        """Number of joints n."""
        return len(self.names)

    @property
    def duration(self) -> float:
        """``t[-1] - t[0]`` [s]."""
        return float(self.t[-1] - self.t[0])

    def reorder(self, names: Sequence[str]) -> Trajectory:
        """The same trajectory with columns in the given order (a permutation of ``names``)."""
        cols = [self.names.index(x) for x in names]
        return Trajectory(self.t, self.q[:, cols], self.dq[:, cols], self.ddq[:, cols], tuple(names), self.source)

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


def _window(t: np.ndarray, duration: float, ramp: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A window rising over ``ramp`` s from 0 to 1 and falling back at the end.

    The edges are the quintic smoothstep ``10x³ - 15x⁴ + 6x⁵``, whose first and second
    derivatives vanish at both ends, so the windowed motion starts and ends at rest with
    zero acceleration.

    Returns:
        w, dw/dt [1/s], d²w/dt² [1/s²], each (M,).
    """
    w, dw, ddw = np.ones_like(t), np.zeros_like(t), np.zeros_like(t)
    for edge, sign in ((t, 1.0), (duration - t, -1.0)):
        inside = edge < ramp
        x = np.clip(edge[inside] / ramp, 0.0, 1.0)
        w[inside] = x**3 * (10.0 - 15.0 * x + 6.0 * x**2)
        dw[inside] = sign * 30.0 * x**2 * (1.0 - x) ** 2 / ramp
        ddw[inside] = 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x) / ramp**2
    return w, dw, ddw


def sine_trajectory(
    robot: RobotSpec,
    duration: float = 10.0,
    *,
    rate: float = 1000.0,
    amplitude: float = 0.3,
    base_frequency: float = 0.25,
    ramp: float = 1.0,
) -> Trajectory:
    """A smooth multi-sine per joint that starts and ends at rest, inside the limits.

    Joint i moves about the middle of its range as ``w(t)·A_i·(sin(ω_i t) + 0.5 sin(2.7 ω_i t))``
    with ``ω_i = 2π·base_frequency·(1 + 0.37 i)`` (distinct frequencies excite the coupling)
    and ``w`` a smoothstep window that rises over ``ramp`` seconds and falls back at the end,
    so the motion starts and ends at rest (dq = ddq = 0). ``A_i`` is ``amplitude`` of the half-range, reduced
    where the velocity or acceleration limit would be exceeded.

    Args:
        robot: the robot; its identified joints and their limits are used.
        duration: length [s], > 2·ramp.
        rate: knot rate [Hz].
        amplitude: fraction of each joint's half-range, in (0, 1).
        base_frequency: lowest sine frequency [Hz], > 0.
        ramp: window rise/fall time [s], > 0.

    Returns:
        The trajectory, named after the robot's identified joints.
    """
    if not (0.0 < amplitude < 1.0 and base_frequency > 0.0 and ramp > 0.0 and duration > 2.0 * ramp and rate > 0.0):
        raise InputError(
            f"sine_trajectory: expected 0 < amplitude < 1, base_frequency > 0, ramp > 0, duration > 2·ramp, rate > 0; "
            f"got {amplitude}, {base_frequency}, {ramp}, {duration}, {rate}"
        )
    limits = robot.limit_arrays()
    lower = np.where(np.isfinite(limits["lower"]), limits["lower"], -math.pi)
    upper = np.where(np.isfinite(limits["upper"]), limits["upper"], math.pi)
    centre, half = 0.5 * (lower + upper), 0.5 * (upper - lower)
    t = np.arange(int(round(duration * rate)) + 1) / rate
    w, dw, ddw = _window(t, duration, ramp)
    n = robot.dof
    q, dq, ddq = (np.empty((t.size, n)) for _ in range(3))
    for i in range(n):
        om = 2.0 * math.pi * base_frequency * (1.0 + 0.37 * i)
        s = np.sin(om * t) + 0.5 * np.sin(2.7 * om * t)
        ds = om * (np.cos(om * t) + 1.35 * np.cos(2.7 * om * t))
        dds = -(om**2) * (np.sin(om * t) + 0.5 * 2.7**2 * np.sin(2.7 * om * t))
        shape_q = w * s
        shape_dq = dw * s + w * ds
        shape_ddq = ddw * s + 2.0 * dw * ds + w * dds
        a = amplitude * half[i] / 1.5  # |s| <= 1.5
        for lim, shape in ((limits["velocity"][i], shape_dq), (limits["acceleration"][i], shape_ddq)):
            peak = float(np.abs(shape).max())
            if math.isfinite(lim) and a * peak > 0.8 * lim:
                a = 0.8 * lim / peak
        q[:, i] = centre[i] + a * shape_q
        dq[:, i] = a * shape_dq
        ddq[:, i] = a * shape_ddq
    return Trajectory(t, q, dq, ddq, robot.joints, source=f"sine_trajectory({robot.name}, {duration:g} s)")
