"""A smooth test trajectory for the recorder.

The record itself, :class:`~sysid.model.trajectory.Trajectory`, and its CSV file
(:mod:`sysid.model.trajectory_csv`) live in :mod:`sysid.model`, where both the excitation
and the acquisition stage read them.

:func:`sine_trajectory` builds a smooth multi-sine that starts and ends at rest inside the
robot's limits: the test trajectory of the acquisition tests and a quick input for
``sysid record`` before ``sysid excite`` exists for a robot.
"""

from __future__ import annotations

import math

import numpy as np

from sysid.errors import InputError
from sysid.model.robot import RobotSpec
from sysid.model.trajectory import Trajectory

__all__ = ["sine_trajectory"]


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
