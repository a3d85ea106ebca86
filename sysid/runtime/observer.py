"""The generalised-momentum disturbance observer, eq. 11–16 of the EveR6 paper.

With DESIGN.md's sign (``M q̈ + C q̇ + G + τ_f = τ_motor + τ_ext``) and ``Ṁ = C + Cᵀ``, the
momentum ``p = M(q) q̇`` (eq. 11) obeys::

    ṗ = τ_motor + Cᵀ(q, q̇) q̇ − G(q) − τ_f(q̇) + τ_ext = β(q, q̇, τ_motor) + τ_ext

and the residual ``r = L (p − ∫(β + r) dt)`` (eq. 15–16) is a first-order low-pass of the
external torque: ``ṙ = L (τ_ext − r)``, per joint with gain L [1/s]. No acceleration and no
inverse of M are needed.

Discretisation, exact first order: over one sample the input ``u = Δp/Δt − β̄`` (β̄ the
trapezoidal mean of β at both ends) is held, and ``r_k = a r_{k−1} + (1 − a) u_k`` with
``a = exp(−L Δt)``. It is stable for every ``L·Δt`` (forward Euler needs ``L·Δt < 2``) and
is exactly the continuous filter's response to a held input. The observer starts from the
first sample's momentum with ``r = 0``: no start-up spike.

The trapezoid is exact only while τ_motor is smooth over a sample. Under a 10 ms interaction
loop it is not: the drivers react to each new command within the period, and one current
sample per period misses that (measured: 4 N·m RMS of false external torque on a 1.5 Hz elbow
motion, against 0.03 N·m with the period's mean). Position drivers report the current averaged
over the period (EPOS4: "current actual value averaged"), so :meth:`MomentumObserver.step`
takes it as ``tau_motor_mean`` and then uses ``u = Δp/Δt − τ̄_motor − mean(h) + mean(τ_f)``,
h = Cᵀq̇ − G; logs that hold only instantaneous samples use the trapezoid, except logs taken
at the drivers' own rate, where the torque is a zero-order hold of each sample and the exact
integral is the previous sample's value (``drive="hold"``).

:meth:`MomentumObserver.step` is the online form; :func:`replay_observer` runs the same
arithmetic over a whole log with the momentum terms and the linear recursion vectorised over
the samples — the two give the same numbers (a test pins it).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from sysid.errors import InputError
from sysid.runtime.dynamics import RigidBodyModel

__all__ = ["ObserverGains", "MomentumObserver", "replay_observer", "MIN_OBSERVER_GAIN"]

#: Smallest observer gain L [1/s] (a 17 min time constant). Below it the estimate never responds
#: within any record, and far below it (L·dt under ~1e-16) the discrete filter's pole exp(−L·dt)
#: rounds to 1 and its steady state is singular (found by the fuzz test: ``--gain 6e-291``).
MIN_OBSERVER_GAIN = 1e-3


@dataclass(frozen=True)
class ObserverGains:
    """Per-joint observer gains L [1/s] (>= :data:`MIN_OBSERVER_GAIN`): the estimate's bandwidth;
    time constant 1/L."""

    L: np.ndarray

    def __post_init__(self) -> None:
        gains = np.atleast_1d(np.asarray(self.L, dtype=float))
        if gains.ndim != 1 or not np.all(np.isfinite(gains) & (gains >= MIN_OBSERVER_GAIN)):
            raise InputError(f"observer gains L must be numbers >= {MIN_OBSERVER_GAIN:g} 1/s (a time constant of at "
                             f"most {1 / MIN_OBSERVER_GAIN / 60:.0f} min), got {self.L!r}; typical: 20-100")
        object.__setattr__(self, "L", gains)

    def decay(self, dt: float) -> np.ndarray:
        """a = exp(−L·dt), shape (n,)."""
        return np.exp(-self.L * dt)


@dataclass
class MomentumObserver:
    """Online observer: call :meth:`step` once per sample with the measurements.

    Attributes:
        dynamics: the model (identified parameters, normally).
        gains: per-joint gains L [1/s].
        dt: sample time [s].
    """

    dynamics: RigidBodyModel
    gains: ObserverGains
    dt: float
    _p: np.ndarray | None = field(default=None, init=False, repr=False)
    _beta: np.ndarray | None = field(default=None, init=False, repr=False)
    _tau: np.ndarray | None = field(default=None, init=False, repr=False)
    _r: np.ndarray | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        n = len(self.dynamics.joints)
        if self.gains.L.shape == (1,):
            self.gains = ObserverGains(np.full(n, self.gains.L[0]))
        if self.gains.L.shape != (n,):
            raise InputError(f"observer gains must be one per joint ({n}), got {self.gains.L.shape[0]}")
        if not (self.dt > 0):
            raise InputError(f"observer sample time must be > 0 s, got {self.dt!r}")
        self._a = self.gains.decay(self.dt)

    def reset(self) -> None:
        """Forget the past; the next :meth:`step` starts the observer."""
        self._p = self._beta = self._r = self._tau = None

    def step(self, q: np.ndarray, dq: np.ndarray, tau_motor: np.ndarray,
             tau_motor_mean: np.ndarray | None = None) -> np.ndarray:
        """One sample: positions [rad], velocities [rad/s], motor torque N·K·I [N·m], each (n,).

        Args:
            q, dq, tau_motor: the measurements of this sample.
            tau_motor_mean: (n,) mean motor torque [N·m] over the interval since the previous
                sample, when the drivers report it; None uses the trapezoid of tau_motor.

        Returns:
            τ̂_ext (n,) [N·m], positive along the joint axis (the push of the environment).
        """
        q = np.asarray(q, dtype=float)
        dq = np.asarray(dq, dtype=float)
        tau_motor = np.asarray(tau_motor, dtype=float)
        p, h = self.dynamics.momentum_terms(q, dq)
        passive = h - self.dynamics.friction(dq, q)  # β without the motor torque
        if self._p is None:
            self._r = np.zeros_like(p)
        else:
            if tau_motor_mean is None:
                drive = 0.5 * (tau_motor + self._tau)
            else:
                drive = np.asarray(tau_motor_mean, dtype=float)
            u = (p - self._p) / self.dt - drive - 0.5 * (passive + self._beta)
            self._r = self._a * self._r + (1.0 - self._a) * u
        self._p, self._beta, self._tau = p, passive, tau_motor
        return self._r.copy()


def replay_observer(dynamics: RigidBodyModel, gains: ObserverGains, t: np.ndarray, q: np.ndarray, dq: np.ndarray,
                    tau_motor: np.ndarray, drive: str = "trapezoid") -> np.ndarray:
    """The observer over a whole log.

    Args:
        dynamics: the model.
        gains: per-joint gains L [1/s] (one value is used for every joint).
        t: (N,) uniformly spaced times [s].
        q, dq, tau_motor: (N, n) positions [rad], velocities [rad/s], motor torque [N·m].
        drive: how the motor torque acts between samples: ``"trapezoid"`` (the mean of both
            ends) or ``"hold"`` (each sample held until the next: logs at the drivers' rate).

    Returns:
        (N, n) τ̂_ext [N·m]; the first row is zero.
    """
    from sysid.signals.iir import SosFilter

    t = np.asarray(t, dtype=float)
    n_samples, n = np.shape(q)
    if t.shape != (n_samples,) or np.shape(dq) != (n_samples, n) or np.shape(tau_motor) != (n_samples, n):
        raise InputError(f"replay needs t (N,) and q, dq, tau_motor (N, {n}); got {t.shape}, {np.shape(dq)}, "
                         f"{np.shape(tau_motor)}")
    if n_samples < 2:
        return np.zeros((n_samples, n))
    steps = np.diff(t)
    dt = float(np.mean(steps))
    if np.max(np.abs(steps - dt)) > 1e-6 * dt + 1e-12:
        raise InputError("observer replay needs uniformly sampled data; resample the log (sysid import) first")
    observer = MomentumObserver(dynamics, gains, dt)  # validates gains against the joints
    p, h = dynamics.momentum_terms_batch(q, dq)  # the per-sample terms, vectorised over the log
    if drive not in ("trapezoid", "hold"):
        raise InputError(f"drive must be trapezoid or hold, got {drive!r}")
    passive = h - dynamics.friction(dq, q)
    tau_motor = np.asarray(tau_motor, dtype=float)
    held = tau_motor[:-1] if drive == "hold" else 0.5 * (tau_motor[1:] + tau_motor[:-1])
    u = (p[1:] - p[:-1]) / dt - held - 0.5 * (passive[1:] + passive[:-1])
    a = observer.gains.decay(dt)
    r = np.zeros((n_samples, n))
    for j in range(n):
        # r_k = a·r_(k-1) + (1 − a)·u_k: a first-order section through the block recursion
        section = np.array([[1.0 - a[j], 0.0, 0.0, 1.0, -a[j], 0.0]])
        r[1:, j] = SosFilter.build(section, 64).lfilter(u[:, j:j + 1])[:, 0]
    return r
