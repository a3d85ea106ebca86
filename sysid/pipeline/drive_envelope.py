"""What is checked before a drive is enabled: the whole envelope of a trajectory, and the ramp to its start.

:func:`check_envelope` refuses (``LimitViolationError``, exit 2) a trajectory that a CiA 402
run could not follow safely, before the bus is even opened:

- joints: the trajectory's must be the drives file's (each with a drive and a motor);
- position, velocity, acceleration and torque against the robot's limits (the same check as
  ``sysid excite``, :func:`sysid.excitation.limits.check_limits`, nominal inverse dynamics
  with friction and armature);
- predicted current ``|τ| / (N·K)`` against each motor's current limit;
- rest at both ends (the ramps in and out are rest-to-rest);
- the bus load of one SYNC period at the drives file's bitrate (SYNC, RPDO1, TPDO1-2; the
  controlword goes only when it changes).

:func:`plan_ramp` is the bounded minimum-jerk move from the measured pose to the trajectory's
start (:func:`sysid.kinematics.minjerk.minjerk_profile`): its duration keeps the peak speed
and acceleration of every joint within ``fraction`` of its limits, and both ends lie in the
joint ranges (a rest-to-rest minimum-jerk move stays between its ends).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sysid.acquisition.canopen.link import frame_bits
from sysid.errors import InputError, LimitViolationError
from sysid.excitation.limits import check_limits
from sysid.kinematics.minjerk import MINJERK_PEAK_VELOCITY_FACTOR, minjerk_profile
from sysid.model.drives_yaml import DrivesSpec
from sysid.model.robot import RobotSpec
from sysid.model.trajectory import Trajectory

__all__ = ["Envelope", "check_envelope", "Ramp", "plan_ramp", "bus_load", "REST_SPEED"]

#: |dq| [rad/s] and |ddq| [rad/s²] below which a trajectory end counts as at rest.
REST_SPEED = 1e-3
_MINJERK_PEAK_ACCEL = 10.0 / math.sqrt(3.0)  # peak |ẍ| of a rest-to-rest move, units of distance / T²
_MAX_LOAD = 0.8


@dataclass(frozen=True)
class Envelope:
    """The checked envelope of a trajectory (every array (n,)).

    Attributes:
        joints: n joint names.
        peak_current: largest predicted |current| [A]. current_limit: motor limits [A].
        bus_load: fraction of the bus one SYNC period uses.
        lines: the limit report's summary lines.
    """

    joints: tuple[str, ...]
    peak_current: np.ndarray
    current_limit: np.ndarray
    bus_load: float

    def as_dict(self) -> dict:
        """JSON-friendly form."""
        return {"peak_current_A": dict(zip(self.joints, self.peak_current.tolist())),
                "current_limit_A": dict(zip(self.joints, [v if math.isfinite(v) else None
                                                          for v in self.current_limit.tolist()])),
                "bus_load": self.bus_load}


def bus_load(drives: DrivesSpec) -> float:
    """Fraction of the bus one SYNC period needs: SYNC, RPDO1, TPDO1-2 of every drive (worst-case stuffing)."""
    n = len(drives.drives)
    bits = frame_bits(1) + n * (frame_bits(6) + 2 * frame_bits(8))
    bits += n * frame_bits(1) * drives.sync_period / drives.heartbeat_producer
    return bits / (drives.bus.bitrate * drives.sync_period)


def check_envelope(robot: RobotSpec, trajectory: Trajectory, drives: DrivesSpec) -> Envelope:
    """Refuse a trajectory beyond any limit, beyond the current envelope, or not at rest at its ends.

    Args:
        robot: the robot (its identified joints are the drives', in order).
        trajectory: the reference, in the robot's joint order.
        drives: the drives file (for the bus load).

    Raises:
        LimitViolationError: a violation (the first few listed, one line).
        InputError: a joint without a motor, or a bus too slow for the SYNC period.
    """
    where = trajectory.source or "trajectory"
    report = check_limits(robot, trajectory)
    if not report.ok:
        lines = report.lines()
        raise LimitViolationError(f"{where}: refused before enabling any drive: {'; '.join(lines[:3])}"
                                  f"{f' (+{len(lines) - 3} more)' if len(lines) > 3 else ''}; regenerate it within "
                                  "the limits (sysid excite checks them)")
    from sysid.excitation.limits import nominal_torque

    from sysid.model.drives import current_from_torque

    current = np.abs(current_from_torque(nominal_torque(robot, trajectory), robot.torque_per_amp()))
    limit = np.array([m.current_limit for m in robot.motors], dtype=float)
    beyond = current > limit
    if beyond.any():
        row, col = np.argwhere(beyond)[0]
        raise LimitViolationError(
            f"{where}: refused before enabling any drive: {robot.joints[col]} needs {current[row, col]:.2f} A at "
            f"t = {trajectory.t[row]:g} s (nominal inverse dynamics), beyond its current limit {limit[col]:.2f} A; "
            "slow the trajectory down or lower its amplitude")
    for end, k in (("start", 0), ("end", -1)):
        moving = (np.abs(trajectory.dq[k]) > REST_SPEED) | (np.abs(trajectory.ddq[k]) > REST_SPEED)
        if moving.any():
            j = int(np.flatnonzero(moving)[0])
            raise LimitViolationError(
                f"{where}: refused before enabling any drive: {robot.joints[j]} is moving at the trajectory's {end} "
                f"(dq = {trajectory.dq[k, j]:.3g} rad/s, ddq = {trajectory.ddq[k, j]:.3g} rad/s²); a drive run starts "
                "and ends at rest: use a windowed trajectory (sysid excite's are)")
    load = bus_load(drives)
    if load > _MAX_LOAD:
        raise InputError(
            f"{drives.source or 'drives'}: {len(drives.drives)} drives at {1e3 * drives.sync_period:g} ms need "
            f"{100 * load:.0f} % of a {drives.bus.bitrate} bit/s bus (at most {100 * _MAX_LOAD:.0f} %); lengthen "
            "sync_period_ms, raise the bitrate or split the drives over buses")
    return Envelope(tuple(robot.joints), current.max(axis=0), limit, load)


@dataclass(frozen=True)
class Ramp:
    """A rest-to-rest minimum-jerk move.

    Attributes:
        start, goal: (n,) poses [rad]. duration: [s] (0: already there).
    """

    start: np.ndarray
    goal: np.ndarray
    duration: float

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(position [rad], velocity [rad/s]), each (n,), at time t [s] after the move's start (clamped)."""
        if self.duration <= 0:
            return self.goal.copy(), np.zeros_like(self.goal)
        q, dq, _ = minjerk_profile(self.start, self.goal, self.duration, np.array([t]))
        return q[0], dq[0]


def plan_ramp(robot: RobotSpec, start: np.ndarray, goal: np.ndarray, fraction: float = 0.25,
              shortest: float = 0.5) -> Ramp:
    """The bounded minimum-jerk move from ``start`` (measured) to ``goal`` (the trajectory's start).

    Args:
        robot: its limits bound the move.
        start, goal: (n,) poses [rad].
        fraction: share of the velocity and acceleration limits the move may use, in (0, 1].
        shortest: shortest duration [s] of a move that is not already there.

    Raises:
        LimitViolationError: a pose outside the joint ranges.
    """
    lim = robot.limit_arrays()
    tol = 1e-6
    for name, pose in (("measured pose", start), ("trajectory start", goal)):
        bad = (pose < lim["lower"] - tol) | (pose > lim["upper"] + tol)
        if bad.any():
            j = int(np.flatnonzero(bad)[0])
            raise LimitViolationError(f"ramp: the {name} of {robot.joints[j]} ({math.degrees(pose[j]):.2f} deg) is "
                                      "outside its range; move the joint into its range first")
    distance = np.abs(goal - start)
    if distance.max() < 1e-9:
        return Ramp(start.copy(), goal.copy(), 0.0)
    vmax = np.where(np.isfinite(lim["velocity"]), lim["velocity"], 1.0) * fraction
    amax = np.where(np.isfinite(lim["acceleration"]), lim["acceleration"], 5.0) * fraction
    duration = max(shortest, float(np.max(MINJERK_PEAK_VELOCITY_FACTOR * distance / vmax)),
                   float(np.sqrt(np.max(_MINJERK_PEAK_ACCEL * distance / amax))))
    return Ramp(start.copy(), goal.copy(), duration)
