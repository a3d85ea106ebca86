"""The joint position loop of the simulated motor drivers (EPOS4-like).

The EveR6 arms are position controlled: each joint's driver closes a PID loop on the
encoder position at the driver rate (1 kHz) and adds velocity and acceleration
feed-forward, as the EPOS4 position mode does::

    e   = q_ref - q_enc                 de = LPF(dq_ref - dq_meas)
    u   = kp·e + ki·∫e dt + kd·de + kff_vel·dq_ref + kff_acc·ddq_ref        [N·m]
    τ_motor = clip(u, -N·K·I_max, +N·K·I_max)

The error derivative passes a first-order low-pass (``derivative_filter_hz``, 50 Hz by
default), as drive derivative terms do: the driver velocity is a difference of encoder
counts, whose one-count steps would otherwise put ``kd·res/dt`` of tick-rate jitter into
the motor torque (about 0.05 N·m on the EveR6 shoulders, half the current-noise floor).
The error is filtered, not the measured velocity, so the filter lag does not act on the
reference motion.

There is no gravity compensation: the integral carries the static load. The integral stops
growing while the output is saturated in the direction of the error (anti-windup by
clamping). Gains are joint-torque gains [N·m/rad, N·m/(rad·s), N·m·s/rad]; the driver turns
the torque into a current set-point ``u/(N·K)`` and its current loop (tens of kHz) is taken
as ideal.

:meth:`ControllerGains.tuned` places the three closed-loop poles of each joint, seen as an
inertia J_i, at ``-ω`` (``J s³ + kd s² + kp s + ki = J (s + ω)³``) with ``ω = 2π·bandwidth``;
feed-forward uses J_i (acceleration) and the nominal viscous friction (velocity).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sysid.errors import InputError

__all__ = ["ControllerGains", "PositionController"]

_FIELDS = ("kp", "ki", "kd", "kff_vel", "kff_acc")


@dataclass(frozen=True, eq=False)
class ControllerGains:
    """Per-joint gains of the position loop, each (n,), joint-torque units.

    Attributes:
        kp: proportional [N·m/rad].
        ki: integral [N·m/(rad·s)].
        kd: derivative [N·m·s/rad].
        kff_vel: velocity feed-forward [N·m·s/rad].
        kff_acc: acceleration feed-forward [N·m·s²/rad] (kg·m²).
        bandwidth_hz: the bandwidth they were tuned for [Hz], or None for hand-set gains.
        derivative_filter_hz: cutoff of the first-order low-pass on the error derivative
            [Hz], > 0; None for no filter.

    Raises:
        InputError: arrays of different lengths, negative or non-finite gains, a bad cutoff.
    """

    kp: np.ndarray
    ki: np.ndarray
    kd: np.ndarray
    kff_vel: np.ndarray
    kff_acc: np.ndarray
    bandwidth_hz: float | None = None
    derivative_filter_hz: float | None = 50.0

    def __post_init__(self) -> None:
        cut = self.derivative_filter_hz
        if cut is not None and not (math.isfinite(cut) and cut > 0.0):
            raise InputError(f"derivative filter: expected a cutoff > 0 Hz (or None), got {cut!r}; use e.g. 50")
        arrays = [np.array(getattr(self, f), dtype=float).reshape(-1) for f in _FIELDS]
        if len({a.shape for a in arrays}) != 1:
            raise InputError(f"controller gains: expected arrays of one length, got {[a.size for a in arrays]}")
        for name, arr in zip(_FIELDS, arrays):
            if not (np.isfinite(arr).all() and (arr >= 0.0).all()):
                raise InputError(f"controller gain {name}: expected finite values >= 0, got {arr.tolist()}")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @property
    def n_joints(self) -> int:
        """Number of joints n."""
        return int(self.kp.size)

    @classmethod
    def tuned(
        cls, inertia: np.ndarray, viscous: np.ndarray, bandwidth_hz: float = 5.0,
        derivative_filter_hz: float | None = 50.0,
    ) -> ControllerGains:
        """Gains placing a triple pole at ``-2π·bandwidth`` for each joint.

        Args:
            inertia: (n,) joint inertia J_i seen by each driver [kg·m²] (diagonal of the
                nominal mass matrix, armature included).
            viscous: (n,) nominal viscous friction [N·m·s/rad], the velocity feed-forward.
            bandwidth_hz: closed-loop bandwidth [Hz], in (0, 50].
            derivative_filter_hz: cutoff of the error-derivative low-pass [Hz], or None.
        """
        if not (math.isfinite(bandwidth_hz) and 0.0 < bandwidth_hz <= 50.0):
            raise InputError(
                f"bandwidth: expected 0 < bandwidth <= 50 Hz, got {bandwidth_hz!r}; use e.g. --bandwidth 5"
            )
        j = np.asarray(inertia, dtype=float)
        om = 2.0 * math.pi * bandwidth_hz
        return cls(kp=3.0 * j * om**2, ki=j * om**3, kd=3.0 * j * om, kff_vel=np.asarray(viscous, dtype=float),
                   kff_acc=j, bandwidth_hz=float(bandwidth_hz), derivative_filter_hz=derivative_filter_hz)

    def as_dict(self, joints: tuple[str, ...]) -> dict:
        """JSON-friendly form, keyed by joint name."""
        out: dict = {"law": "u = kp*e + ki*int(e) + kd*LPF(de) + kff_vel*dq_ref + kff_acc*ddq_ref, clipped to "
                            "N*K*I_max",
                     "bandwidth_hz": self.bandwidth_hz, "derivative_filter_hz": self.derivative_filter_hz}
        for name in _FIELDS:
            out[name] = dict(zip(joints, getattr(self, name).tolist()))
        return out


class PositionController:
    """The discrete position loop of n drivers (mutable state: the error integrals).

    Args:
        gains: the gains, (n,) each.
        torque_limit: (n,) largest motor torque magnitude N·K·I_max [N·m] (inf allowed).
        dt: driver period [s].
    """

    def __init__(self, gains: ControllerGains, torque_limit: np.ndarray, dt: float) -> None:
        self.gains = gains
        self.torque_limit = np.asarray(torque_limit, dtype=float)
        if self.torque_limit.shape != (gains.n_joints,) or not (self.torque_limit > 0.0).all():
            raise InputError(
                f"torque limit: expected {gains.n_joints} values > 0 N·m, got {self.torque_limit.tolist()}"
            )
        self.dt = float(dt)
        cut = gains.derivative_filter_hz
        self._alpha = 1.0 if cut is None else 1.0 - math.exp(-2.0 * math.pi * cut * self.dt)
        self.integral = np.zeros(gains.n_joints)
        self.de_filtered = np.zeros(gains.n_joints)

    def reset(self, holding_torque: np.ndarray | None = None) -> None:
        """Clear the derivative filter and the integrals, or preload the integrals so the
        output at zero error is ``holding_torque``.

        Args:
            holding_torque: (n,) torque [N·m] the driver has settled to (e.g. the gravity
                torque at the start pose), or None for zero.
        """
        self.integral = np.zeros(self.gains.n_joints)
        self.de_filtered = np.zeros(self.gains.n_joints)
        if holding_torque is not None:
            ki = self.gains.ki
            hold = np.clip(np.asarray(holding_torque, dtype=float), -self.torque_limit, self.torque_limit)
            self.integral = np.divide(hold, ki, out=np.zeros_like(hold), where=ki > 0.0)

    def command(
        self, q_ref: np.ndarray, dq_ref: np.ndarray, ddq_ref: np.ndarray, q_meas: np.ndarray, dq_meas: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """One tick of the loop.

        Args:
            q_ref, dq_ref, ddq_ref: (n,) reference [rad, rad/s, rad/s²].
            q_meas, dq_meas: (n,) encoder position [rad] and measured velocity [rad/s].

        Returns:
            The saturated motor torque (n,) [N·m] and a boolean (n,) mask of saturated joints.
        """
        g = self.gains
        e = q_ref - q_meas
        integral = self.integral + e * self.dt
        de = self.de_filtered + self._alpha * ((dq_ref - dq_meas) - self.de_filtered)
        self.de_filtered = de
        u = g.kp * e + g.ki * integral + g.kd * de + g.kff_vel * dq_ref + g.kff_acc * ddq_ref
        tau = np.clip(u, -self.torque_limit, self.torque_limit)
        saturated = tau != u
        if saturated.any():
            integral = np.where(saturated & (e * u > 0.0), self.integral, integral)
        self.integral = integral
        return tau, saturated
