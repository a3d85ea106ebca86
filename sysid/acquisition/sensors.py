"""What the motor drivers measure, and joint torque from motor current (eq. 6).

The EveR6 drivers report, per joint and control tick, the encoder position, a velocity
differentiated from it, and the motor current. The simulated sensors model:

* **Encoder**: ``counts`` per motor turn (default 4096 lines · 4 quadrature = 16384), so the
  joint-side resolution is ``2π / (counts · N)`` rad (N the gear ratio); the reading is the
  true angle rounded to it (homed at q = 0).
* **Velocity**: the driver's backward difference of two successive encoder readings,
  ``(q_enc[k] - q_enc[k-1]) / dt`` at the driver rate (resolution ``2π/(counts·N·dt)``).
* **Current**: the true motor current ``I = τ_motor / (N·K)``, optionally through a first-order
  low-pass (``current_lag_s``: the drive averages its current reading, as an EPOS does), plus
  Gaussian noise of stationary standard deviation ``current_noise`` [A], white or coloured
  (``noise_color``: AR(1) per driver tick), rounded to ``current_resolution`` [A].

The current lag is ``τ_c dI/dt = I_true − I`` with time constant ``τ_c = current_lag_s`` (cut-off
``f_c = 1/(2π τ_c)``), run causally at the driver rate with the input averaged over the tick:
``I_k = a I_{k-1} + (1 − a)(x_k + x_{k-1})/2``, ``a = exp(−dt/τ_c)``. Its gain at 0 Hz is 1
and its low-frequency group delay is ``dt/2 + a/(1 − a)`` driver ticks ``= τ_c + dt²/(12 τ_c) + …``
(:meth:`SensorModel.current_lag_delay`): what a fit's delay estimate should find.

Coloured noise is ``n_k = ρ n_{k-1} + sqrt(1 − ρ²) σ_I e_k`` (e white, unit variance), so its
stationary standard deviation stays ``σ_I`` whatever ρ (``noise_color``, in [0, 1); 0 is white).

Torque from current is eq. 6 of the paper, ``τ = N·K·I`` (:func:`sysid.model.drives.torque_from_current`). With
these sensors the torque noise floor of joint i is ``N_i·K_i·σ_eff`` with
``σ_eff = sqrt(σ_I² + Δ_I²/12)`` (Δ_I²/12 is the rounding variance), which a fit's RMSE on
simulated data should approach (:meth:`SensorModel.torque_noise_floor`). With coloured noise
the floor is the same number, the RMSE of the true parameters against the raw torque; but more
of the noise lies below the fit's low-pass cut-off (its correlation time ``−dt/ln ρ`` is
longer than a tick), so it survives the filter, the parameters are noisier, and a fit's held-out
error sits further above the floor than with white noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sysid.errors import InputError
from sysid.model.drives import torque_from_current
from sysid.model.robot import RobotSpec

__all__ = ["MAX_CURRENT_A", "MAX_CURRENT_LAG_S", "CurrentLag", "SensorModel"]


#: The largest current noise or resolution [A] a sensor model accepts (no drive measures kA).
MAX_CURRENT_A = 1e3
#: The longest current-lag time constant [s] a sensor model accepts (a drive averaging over 1 s is broken).
MAX_CURRENT_LAG_S = 1.0


@dataclass(frozen=True)
class SensorModel:
    """Noise and resolution of the simulated driver measurements.

    Attributes:
        current_noise: standard deviation of the current noise σ_I [A], >= 0.
        current_resolution: current quantum Δ_I [A], >= 0 (0: no rounding).
        encoder_counts: encoder counts per motor turn (after quadrature), >= 1; 0 means a
            perfect (unquantised) encoder.
        current_lag_s: time constant τ_c [s] of the first-order low-pass the drive reports
            its current through, in [0, 1] (0: none; cut-off 1/(2π τ_c)).
        noise_color: AR(1) coefficient ρ of the current noise per driver tick, in [0, 1)
            (0: white); the stationary standard deviation stays ``current_noise``.
    """

    current_noise: float = 0.025
    current_resolution: float = 0.001
    encoder_counts: int = 16384
    current_lag_s: float = 0.0
    noise_color: float = 0.0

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
        lag = self.current_lag_s
        if isinstance(lag, bool) or not (isinstance(lag, (int, float)) and math.isfinite(lag)
                                         and 0.0 <= lag <= MAX_CURRENT_LAG_S):
            shown = str(lag * 1e3 if isinstance(lag, (int, float)) else lag)[:24]
            raise InputError(f"current lag: expected a time constant in [0, {1e3 * MAX_CURRENT_LAG_S:g}] ms, got "
                             f"{shown} ms; use e.g. --current-lag-ms 2 (0: none)")
        rho = self.noise_color
        if isinstance(rho, bool) or not (isinstance(rho, (int, float)) and math.isfinite(rho) and 0.0 <= rho < 1.0):
            raise InputError(f"noise colour: expected an AR(1) coefficient in [0, 1), got {str(rho)[:24]}; use e.g. "
                             "--noise-color 0.9 (0: white)")

    def current_lag_coefficient(self, dt: float) -> float:
        """a = exp(−dt/τ_c) of the current lag at driver period dt [s] (0 when there is no lag)."""
        return math.exp(-dt / self.current_lag_s) if self.current_lag_s > 0 else 0.0

    def current_lag_delay(self, dt: float) -> float:
        """Low-frequency group delay [s] of the current lag at driver period dt [s]: ``dt·(1/2 + a/(1−a))``
        (0 without a lag), which is ``τ_c + dt²/(12 τ_c)`` to within ``dt⁴/τ_c³/720``."""
        if self.current_lag_s <= 0:
            return 0.0
        a = self.current_lag_coefficient(dt)
        return dt * (0.5 + a / (1.0 - a))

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
            "current_model": "I = lag(tau_motor/(N*K)) + noise of std sigma, rounded to the resolution",
            "current_lag_time_constant_s": self.current_lag_s,
            "current_lag_cutoff_hz": 1.0 / (2.0 * math.pi * self.current_lag_s) if self.current_lag_s > 0 else None,
            "current_lag_model": ("none" if self.current_lag_s <= 0 else
                                  "first-order low-pass tau_c dI/dt = I_true - I at the driver rate, input averaged "
                                  "over the tick: I_k = a I_(k-1) + (1-a)(x_k + x_(k-1))/2, a = exp(-dt/tau_c)"),
            "noise_color_ar1": self.noise_color,
            "noise_model": ("white Gaussian" if self.noise_color == 0 else
                            "AR(1) per driver tick n_k = rho n_(k-1) + sqrt(1-rho^2) sigma e_k (stationary std sigma)"),
            "encoder_counts_per_motor_turn": self.encoder_counts,
            "encoder_model": "true joint angle rounded to 2*pi/(counts*N), homed at q = 0",
            "velocity_model": "backward difference of successive encoder readings at the driver rate",
        }
        if robot is not None:
            nk = robot.torque_per_amp()
            gear = np.array([m.gear_ratio for m in robot.motors])
            out["encoder_resolution_rad"] = dict(zip(robot.joints, self.encoder_resolution(gear).tolist()))
            out["torque_noise_floor_Nm"] = dict(zip(robot.joints, self.torque_noise_floor(nk).tolist()))
            out["torque_noise_floor_note"] = ("N*K*sqrt(sigma_I^2 + resolution^2/12) per joint: the true parameters' "
                                              "RMSE against the raw torque, white or coloured (coloured noise "
                                              "keeps its std but more of it passes the fit's low-pass)")
        return out



class CurrentLag:
    """The drive's first-order current lag, run tick by tick (see the module docstring).

    Args:
        time_constant: τ_c [s], >= 0 (0: the reading passes unchanged).
        dt: driver period [s], > 0.
    """

    def __init__(self, time_constant: float, dt: float) -> None:
        self.a = math.exp(-dt / time_constant) if time_constant > 0 else 0.0
        self._state: np.ndarray | None = None
        self._input: np.ndarray | None = None

    def reset(self) -> None:
        """Forget the past: the next input is taken as held for ever (the filter settled on it)."""
        self._state = self._input = None

    def __call__(self, current: np.ndarray) -> np.ndarray:
        """The lagged reading [A], shape of ``current`` (n,), of this tick's true current [A]."""
        if self.a == 0.0:
            return current
        if self._state is None:
            self._state, self._input = current, current
        self._state = self.a * self._state + (1.0 - self.a) * 0.5 * (current + self._input)
        self._input = current
        return self._state
