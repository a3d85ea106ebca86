"""A joint PID with input, feedback and output saturation and anti-windup (seed 001, §3.2).

The report closes a PID per joint at its 8 ms control period (:data:`CONTROL_PERIOD_S`,
a preset, not a constant: any period the plant accepts works) and extends it as in its
Fig. 3.10: saturation at the PID input and on the feedback route, and at the output "to
protect the robot from over-rotating". Here, per joint and tick::

    r    = clip(q_ref,  lower, upper)          input saturation (no reference past a limit)
    y    = clip(q_meas, lower, upper)          feedback-route saturation
    e    = clip(r − y, −e_max, +e_max)         error saturation (bounded step response)
    ė    = LPF(dq_ref − dq_meas)               derivative of the error, first-order low-pass
    u    = kp·e + ki·∫e dt + kd·ė + τ_ff(r)    τ_ff: a feed-forward torque, e.g. gravity
    τ    = clip(u, −τ_max, +τ_max)             output saturation (the motor's N·K·I_max)

Anti-windup by conditional integration: the integral does not grow while the output is
saturated in the direction of the error; the integral torque ``ki·∫e`` is also kept within
``±τ_max``. The report had no τ_ff; :mod:`sysid.runtime.gravity` gives the one it lacked.

:class:`JointPID` has the controller interface of
:class:`~sysid.acquisition.plant.SimulatedRobot` (``reset``, ``command``), so it replaces the
drivers' position loop of the simulated robot: the command computed from the encoder of
tick k is the torque applied over tick k (no extra sample of delay).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from sysid.errors import InputError

__all__ = ["CONTROL_PERIOD_S", "DEFAULT_BANDWIDTH_HZ", "DEFAULT_INTEGRAL_TIME_S", "PIDGains", "PIDTerms", "JointPID"]

#: Seed 001's control period [s] (8 ms, §3.1.2).
CONTROL_PERIOD_S: float = 0.008
#: PD bandwidth of the default tuning [Hz]: ω·dt = 0.25 at 8 ms, well inside the sampled loop's range.
DEFAULT_BANDWIDTH_HZ: float = 5.0
#: Integral time constant of the default tuning [s].
DEFAULT_INTEGRAL_TIME_S: float = 2.0


def _vector(value: object, n: int | None, what: str, *, positive: bool = False) -> np.ndarray:
    arr = np.array(value, dtype=float).reshape(-1)
    if n is not None and arr.size == 1 and n != 1:
        arr = np.full(n, float(arr[0]))
    if (n is not None and arr.shape != (n,)) or np.isnan(arr).any() or (arr < 0.0).any() \
            or (positive and not (arr > 0.0).all()):
        sign = "> 0" if positive else ">= 0"
        raise InputError(f"PID {what}: expected {n if n is not None else 'n'} values {sign}, got {arr.tolist()}")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class PIDGains:
    """Per-joint PID gains and the error saturation, each (n,), joint-torque units.

    Attributes:
        kp: proportional [N·m/rad], finite >= 0.
        ki: integral [N·m/(rad·s)], finite >= 0.
        kd: derivative [N·m·s/rad], finite >= 0.
        error_limit: e_max of the input saturation [rad], > 0 (inf: none); a scalar is
            broadcast.
        derivative_filter_hz: cutoff of the error-derivative low-pass [Hz], > 0, or None.

    Raises:
        InputError: negative, non-finite or mismatched gains, a bad cutoff.
    """

    kp: np.ndarray
    ki: np.ndarray
    kd: np.ndarray
    error_limit: np.ndarray | float = math.inf
    derivative_filter_hz: float | None = 20.0

    def __post_init__(self) -> None:
        kp = _vector(self.kp, None, "kp")
        n = kp.size
        for name in ("kp", "ki", "kd"):
            arr = _vector(getattr(self, name), n, name)
            if not np.isfinite(arr).all():
                raise InputError(f"PID {name}: expected finite gains, got {arr.tolist()}")
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "error_limit", _vector(self.error_limit, n, "error_limit [rad]", positive=True))
        cut = self.derivative_filter_hz
        if cut is not None and not (math.isfinite(cut) and cut > 0.0):
            raise InputError(f"PID derivative filter: expected a cutoff > 0 Hz (or None), got {cut!r}")

    @property
    def n_joints(self) -> int:
        """Number of joints n."""
        return int(self.kp.size)

    @classmethod
    def tuned(
        cls, inertia: np.ndarray, bandwidth_hz: float = DEFAULT_BANDWIDTH_HZ,
        integral_time_s: float = DEFAULT_INTEGRAL_TIME_S,
        error_limit: float = math.radians(30.0), derivative_filter_hz: float | None = 20.0,
    ) -> PIDGains:
        """Gains from the joint inertia alone, as a step-response tuning tool gives them.

        The PD part places a critically damped pole pair at ``ω = 2π·bandwidth`` on each
        joint seen as an inertia J (``kp = J ω²``, ``kd = 2 J ω``); the integral has time
        constant T_i (``ki = kp / T_i``). Gravity is not part of this model — that is what
        the report found.

        Args:
            inertia: (n,) joint inertia J_i [kg·m²] (diagonal of the nominal mass matrix,
                armature included).
            bandwidth_hz: PD bandwidth [Hz], > 0.
            integral_time_s: T_i [s], > 0 (inf: no integral).
            error_limit: e_max [rad], > 0.
            derivative_filter_hz: derivative low-pass cutoff [Hz], or None.
        """
        if not (math.isfinite(bandwidth_hz) and bandwidth_hz > 0.0):
            raise InputError(f"PID bandwidth: expected a value > 0 Hz, got {bandwidth_hz!r}; use e.g. 5")
        if not (integral_time_s > 0.0):
            raise InputError(f"PID integral time: expected a value > 0 s (inf for none), got {integral_time_s!r}")
        j = _vector(inertia, None, "inertia [kg·m²]", positive=True)
        om = 2.0 * math.pi * bandwidth_hz
        kp = j * om**2
        return cls(kp=kp, ki=kp / integral_time_s, kd=2.0 * j * om, error_limit=error_limit,
                   derivative_filter_hz=derivative_filter_hz)

    def as_dict(self, joints: tuple[str, ...]) -> dict:
        """JSON-friendly form, keyed by joint name."""
        out: dict = {"law": "u = kp*e + ki*int(e) + kd*LPF(de) + tau_ff(q_ref), e = clip(clip(q_ref) - clip(q), "
                            "+-error_limit), tau = clip(u, +-tau_max), conditional-integration anti-windup",
                     "derivative_filter_hz": self.derivative_filter_hz}
        for name in ("kp", "ki", "kd", "error_limit"):
            out[name] = dict(zip(joints, getattr(self, name).tolist()))
        return out


@dataclass(frozen=True, slots=True)
class PIDTerms:
    """The terms of the last command (not validated), each (n,) [N·m].

    Attributes:
        p, i, d: proportional, integral, derivative torque. ff: feed-forward torque.
        u: unsaturated sum. tau: saturated output. e: saturated error [rad].
    """

    p: np.ndarray
    i: np.ndarray
    d: np.ndarray
    ff: np.ndarray
    u: np.ndarray
    tau: np.ndarray
    e: np.ndarray


class JointPID:
    """The discrete PID of n joints (mutable state: integrals and derivative filter).

    Args:
        gains: the gains, (n,) each.
        dt: control period [s], > 0 (:data:`CONTROL_PERIOD_S` in the report).
        torque_limit: (n,) output saturation τ_max [N·m], > 0 (inf allowed).
        lower, upper: (n,) joint range [rad] of the input and feedback saturation; None for
            none.
        feedforward: τ_ff(q_ref) -> (n,) [N·m] evaluated at the saturated reference, e.g. a
            :class:`~sysid.runtime.gravity.GravityCompensation`; None for none.

    Raises:
        InputError: sizes that disagree with the gains, a bad period or limit.
    """

    def __init__(
        self, gains: PIDGains, dt: float, torque_limit: np.ndarray, lower: np.ndarray | None = None,
        upper: np.ndarray | None = None, feedforward: Callable[[np.ndarray], np.ndarray] | None = None,
    ) -> None:
        n = gains.n_joints
        if not (math.isfinite(dt) and dt > 0.0):
            raise InputError(f"PID period: expected dt > 0 s, got {dt!r}; the report's is {CONTROL_PERIOD_S}")
        self.gains = gains
        self.dt = float(dt)
        self.torque_limit = _vector(torque_limit, n, "torque limit [N·m]", positive=True)
        self.lower = np.full(n, -np.inf) if lower is None else np.array(lower, dtype=float).reshape(n)
        self.upper = np.full(n, np.inf) if upper is None else np.array(upper, dtype=float).reshape(n)
        if (self.lower > self.upper).any():
            raise InputError("PID joint range: a lower limit exceeds its upper one; fix the limits")
        self.feedforward = feedforward
        cut = gains.derivative_filter_hz
        self._alpha = 1.0 if cut is None else 1.0 - math.exp(-2.0 * math.pi * cut * self.dt)
        self.integral = np.zeros(n)
        self.de_filtered = np.zeros(n)
        self.last: PIDTerms | None = None

    @property
    def n_joints(self) -> int:
        """Number of joints n."""
        return self.gains.n_joints

    def _ff(self, r: np.ndarray) -> np.ndarray:
        return np.zeros(self.n_joints) if self.feedforward is None else np.asarray(self.feedforward(r), dtype=float)

    def reset(self, holding_torque: np.ndarray | None = None, q_ref: np.ndarray | None = None) -> None:
        """Clear the state, or preload the integral so the output at zero error is ``holding_torque``.

        Args:
            holding_torque: (n,) torque [N·m] the loop has settled to while holding a pose
                (e.g. the gravity torque there), or None for a zero integral.
            q_ref: (n,) the pose held [rad]; the feed-forward there is subtracted from the
                integral's share. None: the integral carries all of ``holding_torque``.
        """
        n = self.n_joints
        self.integral = np.zeros(n)
        self.de_filtered = np.zeros(n)
        self.last = None
        if holding_torque is None:
            return
        hold = np.clip(np.asarray(holding_torque, dtype=float).reshape(n), -self.torque_limit, self.torque_limit)
        if q_ref is not None:
            hold = hold - self._ff(np.clip(np.asarray(q_ref, dtype=float).reshape(n), self.lower, self.upper))
        i_torque = np.clip(hold, -self.torque_limit, self.torque_limit)
        ki = self.gains.ki
        self.integral = np.divide(i_torque, ki, out=np.zeros(n), where=ki > 0.0)

    def command(
        self, q_ref: np.ndarray, dq_ref: np.ndarray, ddq_ref: np.ndarray, q_meas: np.ndarray, dq_meas: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """One tick of the loop.

        Args:
            q_ref: (n,) reference [rad]. dq_ref: (n,) [rad/s]. ddq_ref: (n,) [rad/s²] (unused:
                the report's PID has no acceleration feed-forward).
            q_meas: (n,) measured position [rad]. dq_meas: (n,) measured velocity [rad/s].

        Returns:
            The saturated torque (n,) [N·m] and a boolean (n,) mask of joints at the output limit.
        """
        g = self.gains
        r = np.clip(q_ref, self.lower, self.upper)
        y = np.clip(q_meas, self.lower, self.upper)
        e = np.clip(r - y, -g.error_limit, g.error_limit)
        de = self.de_filtered + self._alpha * ((dq_ref - dq_meas) - self.de_filtered)
        self.de_filtered = de
        ff = self._ff(r)
        integral = self.integral + e * self.dt
        i_torque = np.clip(g.ki * integral, -self.torque_limit, self.torque_limit)
        integral = np.divide(i_torque, g.ki, out=integral, where=g.ki > 0.0)
        u = g.kp * e + i_torque + g.kd * de + ff
        tau = np.clip(u, -self.torque_limit, self.torque_limit)
        saturated = tau != u
        if saturated.any():  # conditional integration: no growth while pushing into the limit
            keep = saturated & (e * u > 0.0)
            integral = np.where(keep, self.integral, integral)
            i_torque = np.where(keep, g.ki * self.integral, i_torque)
        self.integral = integral
        self.last = PIDTerms(p=g.kp * e, i=i_torque, d=g.kd * de, ff=ff, u=u, tau=tau, e=e)
        return tau, saturated
