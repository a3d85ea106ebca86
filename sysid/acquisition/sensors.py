"""What the motor drivers measure, and joint torque from motor current (eq. 6).

The EveR6 drivers report, per joint and control tick, the encoder position, a velocity
differentiated from it, and the motor current. The simulated sensors model:

* **Encoder**: ``counts`` per motor turn (default 4096 lines · 4 quadrature = 16384), so the
  joint-side resolution is ``2π / (counts · N)`` rad (N the gear ratio); the reading is the
  true angle rounded to it (homed at q = 0).
* **Velocity**: the driver's backward difference of two successive encoder readings,
  ``(q_enc[k] - q_enc[k-1]) / dt`` at the driver rate (resolution ``2π/(counts·N·dt)``).
* **Current**: the true motor current ``I = τ_motor / (N·K)`` plus white Gaussian noise of
  standard deviation ``current_noise`` [A], rounded to ``current_resolution`` [A].

Torque from current is eq. 6 of the paper, ``τ = N·K·I`` (:func:`sysid.model.drives.torque_from_current`). With
these sensors the torque noise floor of joint i is ``N_i·K_i·σ_eff`` with
``σ_eff = sqrt(σ_I² + Δ_I²/12)`` (Δ_I²/12 is the rounding variance), which a fit's RMSE on
simulated data should approach (:meth:`SensorModel.torque_noise_floor`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sysid.errors import InputError
from sysid.model.drives import torque_from_current
from sysid.model.robot import RobotSpec

__all__ = ["MAX_CURRENT_A", "SensorModel"]


#: The largest current noise or resolution [A] a sensor model accepts (no drive measures kA).
MAX_CURRENT_A = 1e3


@dataclass(frozen=True)
class SensorModel:
    """Noise and resolution of the simulated driver measurements.

    Attributes:
        current_noise: standard deviation of the current noise σ_I [A], >= 0.
        current_resolution: current quantum Δ_I [A], >= 0 (0: no rounding).
        encoder_counts: encoder counts per motor turn (after quadrature), >= 1; 0 means a
            perfect (unquantised) encoder.
    """

    current_noise: float = 0.025
    current_resolution: float = 0.001
    encoder_counts: int = 16384

    def __post_init__(self) -> None:
        for name in ("current_noise", "current_resolution"):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0.0 <= value <= MAX_CURRENT_A):
                raise InputError(
                    f"{name}: expected a value in [0, {MAX_CURRENT_A:g}] A, got {str(value)[:24]}; use e.g. 0.025 "
                    "(noise), 0.001 (resolution)"
                )
        counts = self.encoder_counts
        if isinstance(counts, bool) or not isinstance(counts, (int, np.integer)) or counts < 0:
            raise InputError(f"encoder_counts: expected an integer >= 0 per motor turn, got {counts!r}; use e.g. 16384")

    @property
    def current_std_effective(self) -> float:
        """σ_eff = sqrt(σ_I² + Δ_I²/12) [A]: noise plus rounding of the current reading."""
        return math.sqrt(self.current_noise**2 + self.current_resolution**2 / 12.0)

    def encoder_resolution(self, gear_ratio: np.ndarray) -> np.ndarray:
        """Joint-side encoder resolution [rad], shape (n,), from the gear ratios N (n,); 0 if unquantised."""
        gear_ratio = np.asarray(gear_ratio, dtype=float)
        if self.encoder_counts == 0:
            return np.zeros_like(gear_ratio)
        return 2.0 * math.pi / (self.encoder_counts * gear_ratio)

    def torque_noise_floor(self, torque_per_amp: np.ndarray) -> np.ndarray:
        """Torque noise floor N·K·σ_eff [N·m], shape (n,), from N·K [N·m/A] of shape (n,)."""
        return torque_from_current(self.current_std_effective, torque_per_amp)

    def as_dict(self, robot: RobotSpec | None = None) -> dict:
        """JSON-friendly description; with a robot, the per-joint resolutions and noise floor."""
        out: dict = {
            "current_noise_std_A": self.current_noise,
            "current_resolution_A": self.current_resolution,
            "current_std_effective_A": self.current_std_effective,
            "current_model": "I = tau_motor/(N*K) + N(0, sigma^2), rounded to the resolution",
            "encoder_counts_per_motor_turn": self.encoder_counts,
            "encoder_model": "true joint angle rounded to 2*pi/(counts*N), homed at q = 0",
            "velocity_model": "backward difference of successive encoder readings at the driver rate",
        }
        if robot is not None:
            nk = robot.torque_per_amp()
            gear = np.array([m.gear_ratio for m in robot.motors])
            out["encoder_resolution_rad"] = dict(zip(robot.joints, self.encoder_resolution(gear).tolist()))
            out["torque_noise_floor_Nm"] = dict(zip(robot.joints, self.torque_noise_floor(nk).tolist()))
            out["torque_noise_floor_note"] = "N*K*sqrt(sigma_I^2 + resolution^2/12) per joint"
        return out

