"""The simulated position-controlled robot: a plant that advances one driver tick per step.

Physics of the true robot (:class:`~sysid.acquisition.truth.TrueRobot`), DESIGN.md's sign::

    M(q) q̈ + C(q, q̇) q̇ + G(q) + τ_f(q̇) = τ_motor + τ_ext
    τ_f = fv·q̇ + fc·s(q̇) + fo (+ the truth's other terms of the friction table),
    s = sysid.regressor.coulomb_shape (tanh(q̇/eps))

``M`` includes the armature (reflected rotor inertia). q̈ comes from pinocchio's ABA.

One :meth:`SimulatedRobot.step` is one driver tick of ``dt = 1/driver_rate``:

1. the encoder is read (true angle rounded to its resolution) and the velocity is the
   backward difference of two readings;
2. the position loop (:class:`~sysid.acquisition.controller.PositionController`) computes the
   saturated motor torque from the reference and these measurements;
3. the measured current is ``τ_motor/(N·K_true)`` (K_true = K of the motors file unless the
   truth has gain factors, :mod:`sysid.acquisition.loads`), through the drive's current lag
   if any, plus noise (white or AR(1)), rounded (:class:`SensorModel`);
4. the state is integrated over the tick with τ_motor and τ_ext held constant (zero-order
   hold), by classical RK4 with ``substeps`` steps per tick.

The measurement returned is the one of the tick's start time ``t``; :attr:`SimulatedRobot.last`
holds the truth at that instant (q, q̇, the exact q̈ of ABA, τ_motor, τ_ext), so that
``RNEA_true(q, q̇, q̈) + τ_f(q̇) = τ_motor + τ_ext`` holds to rounding error.

The measurement noise comes from its own generator (``seed``); it never feeds back into the
motion (the loop closes on the encoder only), so two seeds give the same true motion.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from sysid.acquisition.controller import ControllerGains, PositionController
from sysid.acquisition.sensors import CurrentLag, SensorModel
from sysid.acquisition.truth import DEFAULT_TRUTH_SEED, TrueRobot, draw_true_robot
from sysid.errors import InputError, ModelError
from sysid.model.drives import current_from_torque
from sysid.model.robot import RobotSpec
from sysid.regressor.friction import DEFAULT_COULOMB_EPS, FrictionLaw

__all__ = ["PlantConfig", "Measurement", "TickTruth", "SimulatedRobot"]

_NOISE_BLOCK = 4096  # ticks of current noise drawn at once


@dataclass(frozen=True)
class PlantConfig:
    """Settings of the simulated drivers and integrator.

    Attributes:
        driver_rate: driver (control and sensor) rate [Hz], in [100, 20000].
        bandwidth_hz: position-loop bandwidth the gains are tuned for [Hz], in (0, 50].
        substeps: RK4 steps per driver tick (>= 1), or None to choose from the stiffest
            friction mode (``dt_sub · (fv + fc/eps)/λ_min(M) <= 1``).
        sensors: noise and resolution of the measurements.
        coulomb_eps: velocity scale of the smooth Coulomb shape [rad/s], > 0; the
            regressor's default, so fits see the same friction function.
    """

    driver_rate: float = 1000.0
    bandwidth_hz: float = 5.0
    substeps: int | None = None
    sensors: SensorModel = field(default_factory=SensorModel)
    coulomb_eps: float = DEFAULT_COULOMB_EPS

    def __post_init__(self) -> None:
        if not (math.isfinite(self.driver_rate) and 100.0 <= self.driver_rate <= 20000.0):
            raise InputError(
                f"driver rate: expected 100..20000 Hz, got {self.driver_rate!r}; use e.g. --driver-rate 1000"
            )
        if not (math.isfinite(self.bandwidth_hz) and 0.0 < self.bandwidth_hz <= 50.0):
            raise InputError(
                f"bandwidth: expected 0 < bandwidth <= 50 Hz, got {self.bandwidth_hz!r}; use e.g. --bandwidth 5"
            )
        if self.substeps is not None and (not isinstance(self.substeps, int) or not 1 <= self.substeps <= 1000):
            raise InputError(f"substeps: expected an integer in 1..1000 (or automatic), got {self.substeps!r}")
        if not (math.isfinite(self.coulomb_eps) and self.coulomb_eps > 0.0):
            raise InputError(
                f"coulomb_eps: the simulation needs a smooth Coulomb shape, eps > 0 rad/s, got {self.coulomb_eps!r}"
            )

    @property
    def dt(self) -> float:
        """Driver period [s]."""
        return 1.0 / self.driver_rate


@dataclass(frozen=True, slots=True)
class Measurement:
    """What the drivers report at one tick (not validated: built every tick).

    Attributes:
        t: tick time [s].
        q: (n,) encoder positions [rad].
        dq: (n,) driver velocities [rad/s].
        current: (n,) measured motor currents [A].
    """

    t: float
    q: np.ndarray
    dq: np.ndarray
    current: np.ndarray


@dataclass(frozen=True, slots=True)
class TickTruth:
    """The true state and torques at the start of the last tick (not validated).

    Attributes:
        t: tick time [s].
        q: (n,) positions [rad]. dq: (n,) velocities [rad/s].
        ddq: (n,) accelerations [rad/s²] (ABA at this state with these torques).
        tau_motor: (n,) saturated motor torque [N·m]. tau_ext: (n,) external torque [N·m].
        saturated: (n,) bool, where the motor torque hit its limit.
    """

    t: float
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    tau_motor: np.ndarray
    tau_ext: np.ndarray
    saturated: np.ndarray


class SimulatedRobot:
    """A steppable simulated robot with EPOS4-like position drivers.

    Args:
        robot: the nominal robot (its motors give N, K, I_max; its model tunes the drivers).
        truth: the true robot to integrate; None draws one from ``truth_seed``.
        config: drivers, sensors and integrator settings.
        seed: seed of the measurement noise (non-negative int).
        truth_seed: seed of the true robot when ``truth`` is None.
        gains: position-loop gains; None tunes them on the nominal model at ``q_tune``.
        q_tune: (n,) pose [rad] for gain tuning and automatic substeps; None for the middle
            of the joint ranges.
        controller: a torque-input mode: replaces the drivers' position loop by any object
            with ``reset(holding_torque)`` and ``command(q_ref, dq_ref, ddq_ref, q_meas,
            dq_meas) -> (tau_motor (n,), saturated (n,) bool)``, as
            :class:`PositionController` has; it saturates its own output. None for the
            position loop with ``gains``.

    Raises:
        InputError: a joint without motor, a bad seed, or gains/poses of the wrong size.
        ModelError: a model whose configuration is not one angle per joint (nq != nv).
    """

    def __init__(
        self,
        robot: RobotSpec,
        truth: TrueRobot | None = None,
        config: PlantConfig | None = None,
        *,
        seed: int = 0,
        truth_seed: int = DEFAULT_TRUTH_SEED,
        gains: ControllerGains | None = None,
        q_tune: np.ndarray | None = None,
        controller: PositionController | None = None,
    ) -> None:
        if robot.model.nq != robot.model.nv:
            raise ModelError(f"robot {robot.name!r}: the simulator needs revolute/prismatic joints (nq == nv)")
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise InputError(f"seed: expected a non-negative integer, got {seed!r}; use e.g. --seed 0")
        self.robot = robot
        self.config = config or PlantConfig()
        self.truth = truth if truth is not None else draw_true_robot(robot, truth_seed)
        self.seed = int(seed)
        self.n = robot.dof
        self.dt = self.config.dt
        self.torque_per_amp = robot.torque_per_amp()  # the motors file's N·K: what the logs convert with
        # the drives' real N·K (the motors file's unless the truth says otherwise)
        self._true_torque_per_amp = (self.torque_per_amp if self.truth.gain_factor is None
                                     else self.torque_per_amp * self.truth.gain_factor)
        self.torque_limit = np.array([m.torque_limit for m in robot.motors], dtype=float)
        gear = np.array([m.gear_ratio for m in robot.motors], dtype=float)
        self.encoder_resolution = self.config.sensors.encoder_resolution(gear)
        if q_tune is None:
            lim = robot.limit_arrays()
            q_tune = np.where(np.isfinite(lim["lower"] + lim["upper"]), 0.5 * (lim["lower"] + lim["upper"]), 0.0)
        q_tune = np.asarray(q_tune, dtype=float)
        if q_tune.shape != (self.n,):
            raise InputError(f"q_tune: expected shape ({self.n},), got {q_tune.shape}")
        nominal = robot.model
        m_nom = pin.crba(nominal, nominal.createData(), q_tune)
        if gains is None:
            gains = ControllerGains.tuned(np.diag(m_nom).copy(), np.array([f.viscous for f in robot.friction]),
                                          self.config.bandwidth_hz)
        if gains.n_joints != self.n:
            raise InputError(f"controller gains: expected {self.n} joints, got {gains.n_joints}")
        self.gains = gains
        self._model = self.truth.model
        self._data = self._model.createData()
        self._fo = self.truth.offset.copy()
        self._eps = self.config.coulomb_eps
        law = self.truth.friction_law()
        self._law = FrictionLaw(law.values, self._eps, law.stribeck_velocity, law.gravity)
        if self.config.substeps is None:
            m_true = pin.crba(self._model, self._data, q_tune)
            m_true = np.triu(m_true) + np.triu(m_true, 1).T
            stiff = float(np.max(self._law.slope()) / np.linalg.eigvalsh(m_true)[0])
            self.substeps = max(1, math.ceil(self.dt * stiff / 1.0))
        else:
            self.substeps = self.config.substeps
        self._controller = controller if controller is not None else PositionController(gains, self.torque_limit,
                                                                                        self.dt)
        self._q = np.zeros(self.n)
        self._v = np.zeros(self.n)
        self._enc_prev = np.zeros(self.n)
        self._t0 = 0.0
        self.ticks = 0
        self.last: TickTruth | None = None
        self._reset_noise()

    # ------------------------------------------------------------------ internals
    def _reset_noise(self) -> None:
        self._rng = np.random.default_rng(self.seed)
        self._noise = np.empty((0, self.n))
        self._noise_row = 0
        self._colored: np.ndarray | None = None  # the AR(1) noise's last value
        self._lag = CurrentLag(self.config.sensors.current_lag_s, self.dt)

    def _next_noise(self) -> np.ndarray:
        sensors = self.config.sensors
        if self._noise_row >= self._noise.shape[0]:
            self._noise = self._rng.standard_normal((_NOISE_BLOCK, self.n)) * sensors.current_noise
            self._noise_row = 0
        row = self._noise[self._noise_row]
        self._noise_row += 1
        rho = sensors.noise_color
        if rho > 0.0:  # AR(1) of stationary std sigma: the first value is drawn from the stationary law
            row = row if self._colored is None else rho * self._colored + math.sqrt(1.0 - rho * rho) * row
            self._colored = row
        return row

    def friction(self, dq: np.ndarray, q: np.ndarray | None = None) -> np.ndarray:
        """True joint friction ``fv·dq + fc·s(dq) + fo`` (+ the truth's other terms) [N·m], shape of dq [rad/s].

        Args:
            dq: velocities [rad/s]; q: positions [rad] of the same shape, needed when the truth
                has load-dependent Coulomb friction (it acts on the nominal gravity torque g(q)).
        """
        return self._law.torque(dq, q=q)

    def _accel(self, q: np.ndarray, v: np.ndarray, drive: np.ndarray) -> np.ndarray:
        return pin.aba(self._model, self._data, q, v, drive - self.friction(v, q))

    def _encoder(self, q: np.ndarray) -> np.ndarray:
        res = self.encoder_resolution
        return np.round(q / res) * res if self.config.sensors.encoder_counts else q.copy()

    # ------------------------------------------------------------------ API
    @property
    def time(self) -> float:
        """Time [s] of the next tick."""
        return self._t0 + self.ticks * self.dt

    @property
    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """True (q [rad], dq [rad/s]) now, each (n,) (copies)."""
        return self._q.copy(), self._v.copy()

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """True gravity torque G(q) [N·m], (n,), at positions q (n,) [rad]."""
        return pin.computeGeneralizedGravity(self._model, self._data, np.asarray(q, dtype=float)).copy()

    def reset(self, q0: np.ndarray, dq0: np.ndarray | None = None, *, t0: float = 0.0, hold: bool = True) -> None:
        """Put the robot at rest (or moving) at ``q0`` and restart the noise stream.

        Args:
            q0: (n,) true start positions [rad].
            dq0: (n,) true start velocities [rad/s]; None for rest.
            t0: time of the first tick [s].
            hold: preload the drivers' integrals with the true holding torque G(q0) + fo,
                as after holding the pose for a while; False starts them at zero (the arm
                sags until the integral catches up).
        """
        q0 = np.array(q0, dtype=float).reshape(-1)
        dq0 = np.zeros(self.n) if dq0 is None else np.array(dq0, dtype=float).reshape(-1)
        if q0.shape != (self.n,) or dq0.shape != (self.n,) or not (np.isfinite(q0).all() and np.isfinite(dq0).all()):
            raise InputError(f"reset: expected finite q0 and dq0 of shape ({self.n},), got {q0.shape}, {dq0.shape}")
        self._q, self._v = q0, dq0
        self._enc_prev = self._encoder(q0 - dq0 * self.dt)
        self._controller.reset(self.gravity(q0) + self._fo if hold else None)
        self._t0 = float(t0)
        self.ticks = 0
        self.last = None
        self._reset_noise()

    def step(
        self,
        q_ref: np.ndarray,
        dq_ref: np.ndarray | None = None,
        ddq_ref: np.ndarray | None = None,
        tau_ext: np.ndarray | None = None,
    ) -> Measurement:
        """Advance one driver tick.

        Args:
            q_ref: (n,) reference position [rad].
            dq_ref: (n,) reference velocity [rad/s] (velocity feed-forward); None for 0.
            ddq_ref: (n,) reference acceleration [rad/s²] (acceleration feed-forward); None for 0.
            tau_ext: (n,) external torque [N·m] over the tick (DESIGN.md sign); None for 0.

        Returns:
            The measurement at the tick's start: encoder q, driver velocity, current.
        """
        zeros = np.zeros(self.n)
        q_ref = np.asarray(q_ref, dtype=float)
        dq_ref = zeros if dq_ref is None else np.asarray(dq_ref, dtype=float)
        ddq_ref = zeros if ddq_ref is None else np.asarray(ddq_ref, dtype=float)
        ext = zeros if tau_ext is None else np.asarray(tau_ext, dtype=float)
        t = self.time
        q, v = self._q, self._v
        enc = self._encoder(q)
        dq_meas = (enc - self._enc_prev) / self.dt
        self._enc_prev = enc
        tau_m, saturated = self._controller.command(q_ref, dq_ref, ddq_ref, enc, dq_meas)
        current = self._lag(current_from_torque(tau_m, self._true_torque_per_amp)) + self._next_noise()
        res = self.config.sensors.current_resolution
        if res > 0.0:
            current = np.round(current / res) * res
        drive = tau_m + ext
        acc = self._accel(q, v, drive)
        self.last = TickTruth(t, q, v, acc, tau_m, ext, saturated)
        h = self.dt / self.substeps
        for sub in range(self.substeps):
            k1v = acc if sub == 0 else self._accel(q, v, drive)
            v2 = v + 0.5 * h * k1v
            k2v = self._accel(q + 0.5 * h * v, v2, drive)
            v3 = v + 0.5 * h * k2v
            k3v = self._accel(q + 0.5 * h * v2, v3, drive)
            v4 = v + h * k3v
            k4v = self._accel(q + h * v3, v4, drive)
            q = q + (h / 6.0) * (v + 2.0 * v2 + 2.0 * v3 + v4)
            v = v + (h / 6.0) * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
        self._q, self._v = q, v
        self.ticks += 1
        return Measurement(t, enc, dq_meas, current)

    def describe(self) -> dict:
        """JSON-friendly description of drivers, integrator and sensors."""
        return {
            "driver_rate_hz": self.config.driver_rate,
            "controller": self.gains.as_dict(self.robot.joints) if isinstance(self._controller, PositionController)
            else {"law": type(self._controller).__name__},
            "torque_limit_Nm": {j: (v if math.isfinite(v) else None)
                                for j, v in zip(self.robot.joints, self.torque_limit.tolist())},
            "integrator": {"method": "rk4", "substeps_per_tick": self.substeps, "step_s": self.dt / self.substeps,
                           "hold": "tau_motor and tau_ext constant over each driver tick"},
            "friction_model": "fv*dq + fc*tanh(dq/eps) + fo (sysid.regressor.coulomb_shape)",
            "coulomb_eps_rad_s": self._eps,
            "sensors": {**self.config.sensors.as_dict(self.robot),
                        "current_lag_delay_s": self.config.sensors.current_lag_delay(self.dt)},
        }
