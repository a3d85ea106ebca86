"""Variable admittance control per joint, eq. 17–22 of the EveR6 paper.

Per joint, with θ̃ = θ_d − θ_m and τ̃ = τ_d − τ̂_ext (eq. 17)::

    M θ̃̈ + B_v θ̃̇ + K_v θ̃ = τ̃         →  θ̈_m = θ̈_d + (K_v θ̃ + B_v θ̃̇ − τ̃) / M     (eq. 18)

With DESIGN.md's sign of τ_ext and τ_d = 0, a push τ̂_ext > 0 accelerates θ_m in +q: the arm
goes along the push.

* **Variable damping** (eq. 19): B_v = α·B_s below τ_min, α·(B_s − ΔB) between, α·B_f above
  τ_max, ΔB growing linearly with |τ̂_ext|.
* **Switching coefficient** (eq. 20): ``α = 1 + β^(sign(τ̂)(θ − θ̄))`` with θ̄ = θ_u for a push
  up and θ_l for a push down. As in the paper, **θ, θ_u, θ_l are in degrees** and β = 3.5: inside
  the range α ≈ 1, a few degrees past a bound α is in the hundreds and the arm stops.
  The exponent is capped at 60 (α ≤ 3.5⁶⁰ ≈ 1.6e32) so that it stays finite.
* **Variable stiffness** (eq. 21): K_a when sign(θ̃·τ̂) ≥ 0 (the person pushes where the robot
  is going anyway: active motion), K_c otherwise (compliance). Departure from the paper: eq. 21
  switches on the sign alone, and with a sensorless estimate τ̂ flickers around zero whenever
  nobody pushes, and the switch itself kicks τ̂ back across zero, so the stiffness toggles every
  period (measured in the simulated handshake: the elbow command chattered at the 50 Hz
  Nyquist rate, 30 deg/s RMS). sysid classifies the intent on τ̂ low-passed with time constant
  ``intent_s`` (0.1 s, the time scale of a person's push, not of the loop), enters the
  compliant mode only for an opposing push above ``switch_torque`` (default τ_min) and leaves
  it below half of that (hysteresis); the stiffness then moves between K_a and K_c with the
  same time constant instead of in one period, so a switch with a large θ̃ does not kick the
  velocity (the position never jumps in either case). ``intent_s = 0`` and
  ``switch_torque = 0`` give eq. 21 exactly.
* **Variable reference** (eq. 22): θ_d = θ_0 + γ_t ∫ τ̂ dt; γ_t in **degrees per N·m·s** (the
  paper's tables give angles in degrees; in radians its γ_t = 5 would move the reference by
  286° for one N·m·s).

M [kg·m²], B [N·m·s/rad] and K [N·m/rad] are SI: the paper's eq. 24 check (ζ ≥ 1) holds for
its Tables 4 and 6 in these units. θ_m is integrated by backward Euler, unconditionally stable
(the elbow's M/B = 2.5 ms is shorter than the 10 ms period) and continuous: switching B_v or
K_v changes only the acceleration, so the commanded position never jumps.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np

from sysid.errors import InputError

__all__ = ["AdmittanceJoint", "VariableAdmittance", "damping_ratio_check", "switching_coefficient",
           "ALPHA_EXPONENT_CAP"]

ALPHA_EXPONENT_CAP = 60.0


@dataclass(frozen=True)
class AdmittanceJoint:
    """Admittance parameters of one joint (SI unless the name says deg).

    Attributes:
        name: joint name.
        mass: M [kg·m²] (> 0).
        b_slow: B_s, damping for slow response [N·m·s/rad].
        b_fast: B_f, damping for fast response [N·m·s/rad] (<= B_s).
        k_active: K_a [N·m/rad] (>= 0).
        k_compliant: K_c [N·m/rad] (>= 0).
        gamma_deg: γ_t of eq. 22 [deg/(N·m·s)] (0: fixed reference).
        theta0_deg: initial reference θ_0 [deg].
        tau_min, tau_max: eq. 19's torque thresholds [N·m] (0 <= tau_min < tau_max).
        upper_deg, lower_deg: θ_u, θ_l of eq. 20 [deg].
        beta: eq. 20's base (3.5 in the paper).
        use_alpha: apply eq. 20 (False: α = 1).
        switch_torque: |τ̂| [N·m] above which an opposing push selects K_c (None: tau_min;
            0: the paper's sign rule).
        intent_s: time constant [s] of the low-pass of τ̂ that eq. 21 classifies (0: raw τ̂).
    """

    name: str
    mass: float
    b_slow: float
    b_fast: float
    k_active: float = 0.0
    k_compliant: float = 0.0
    gamma_deg: float = 0.0
    theta0_deg: float = 0.0
    tau_min: float = 0.5
    tau_max: float = 3.0
    upper_deg: float = 180.0
    lower_deg: float = -180.0
    beta: float = 3.5
    use_alpha: bool = True
    switch_torque: float | None = None
    intent_s: float = 0.1

    def __post_init__(self) -> None:
        where = f"admittance of {self.name}"
        if self.switch_torque is not None and not (self.switch_torque >= 0):
            raise InputError(f"{where}: switch_torque must be >= 0 N·m, got {self.switch_torque}")
        if not (self.intent_s >= 0):
            raise InputError(f"{where}: intent_s must be >= 0 s, got {self.intent_s}")
        if not (self.mass > 0 and self.b_fast > 0 and self.b_slow >= self.b_fast):
            raise InputError(f"{where}: need M > 0 and B_s >= B_f > 0, got M={self.mass}, B_s={self.b_slow}, "
                             f"B_f={self.b_fast}")
        if self.k_active < 0 or self.k_compliant < 0:
            raise InputError(f"{where}: stiffness must be >= 0")
        if not (0 <= self.tau_min < self.tau_max):
            raise InputError(f"{where}: need 0 <= tau_min < tau_max, got {self.tau_min}, {self.tau_max}")
        if not (self.lower_deg < self.upper_deg):
            raise InputError(f"{where}: need theta_l < theta_u, got {self.lower_deg}, {self.upper_deg} deg")
        if not (self.beta > 1):
            raise InputError(f"{where}: beta must be > 1, got {self.beta}")

    def damping_ratios(self) -> dict[str, float]:
        """ζ = B/(2√(M K)) of eq. 24 for B_s and B_f with the active stiffness (inf when K = 0)."""
        out = {}
        for label, b in (("slow", self.b_slow), ("fast", self.b_fast)):
            k = self.k_active
            out[label] = math.inf if k == 0 else b / (2.0 * math.sqrt(self.mass * k))
        return out


def damping_ratio_check(joints: list[AdmittanceJoint] | tuple[AdmittanceJoint, ...]) -> list[str]:
    """Eq. 24: one warning per joint and damping whose ζ < 1 (under-damped), also emitted."""
    problems = []
    for joint in joints:
        for label, zeta in joint.damping_ratios().items():
            if zeta < 1.0 - 1e-9:
                problems.append(f"{joint.name}: B_{label[0]} gives damping ratio {zeta:.2f} < 1 (eq. 24); the "
                                "admittance will overshoot — raise B or lower K_a or M")
    for message in problems:
        warnings.warn(message, stacklevel=2)
    return problems


def switching_coefficient(theta_deg: np.ndarray, tau_hat: np.ndarray, upper_deg: np.ndarray, lower_deg: np.ndarray,
                          beta: np.ndarray) -> np.ndarray:
    """Eq. 20, vectorised: α = 1 + β^(sign(τ̂)(θ − θ̄)), angles in degrees."""
    sign = np.sign(tau_hat)
    bar = np.where(tau_hat > 0, upper_deg, lower_deg)
    exponent = np.minimum(sign * (theta_deg - bar), ALPHA_EXPONENT_CAP)
    return 1.0 + np.power(beta, exponent)


@dataclass
class VariableAdmittance:
    """The admittance of several joints, advanced once per control period.

    Attributes:
        joints: per-joint parameters.
        dt: control period [s].
        lower_rad, upper_rad: (m,) hard position limits of the command [rad] (the robot's).
    """

    joints: tuple[AdmittanceJoint, ...]
    dt: float
    lower_rad: np.ndarray | None = None
    upper_rad: np.ndarray | None = None
    theta_m: np.ndarray = field(init=False)
    dtheta_m: np.ndarray = field(init=False)
    integral: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        if not (self.dt > 0):
            raise InputError(f"admittance period must be > 0 s, got {self.dt!r}")
        j = self.joints
        self._mass = np.array([x.mass for x in j])
        self._bs = np.array([x.b_slow for x in j])
        self._bf = np.array([x.b_fast for x in j])
        self._ka = np.array([x.k_active for x in j])
        self._kc = np.array([x.k_compliant for x in j])
        self._gamma = np.radians([x.gamma_deg for x in j])  # rad/(N·m·s)
        self._theta0 = np.radians([x.theta0_deg for x in j])
        self._tmin = np.array([x.tau_min for x in j])
        self._tmax = np.array([x.tau_max for x in j])
        self._up = np.array([x.upper_deg for x in j])
        self._lo = np.array([x.lower_deg for x in j])
        self._beta = np.array([x.beta for x in j])
        self._alpha_on = np.array([x.use_alpha for x in j])
        self._switch = np.array([x.tau_min if x.switch_torque is None else x.switch_torque for x in j])
        tc = np.array([x.intent_s for x in j])
        self._intent_a = np.where(tc > 0, np.exp(-self.dt / np.where(tc > 0, tc, 1.0)), 0.0)
        m = len(j)
        self.lower_rad = np.full(m, -np.inf) if self.lower_rad is None else np.asarray(self.lower_rad, float)
        self.upper_rad = np.full(m, np.inf) if self.upper_rad is None else np.asarray(self.upper_rad, float)
        self.reset(self._theta0)

    @property
    def names(self) -> tuple[str, ...]:
        """Joint names."""
        return tuple(x.name for x in self.joints)

    def reset(self, theta_m: np.ndarray, dtheta_m: np.ndarray | None = None) -> None:
        """Start from a commanded position [rad] (and velocity [rad/s]); the reference integral is zeroed."""
        self.theta_m = np.array(theta_m, dtype=float)
        self.dtheta_m = np.zeros_like(self.theta_m) if dtheta_m is None else np.array(dtheta_m, dtype=float)
        self.integral = np.zeros_like(self.theta_m)
        self.compliant = np.zeros(self.theta_m.shape, dtype=bool)
        self.intent = np.zeros(self.theta_m.shape)
        self.stiffness = self._ka.copy()
        self.last = {}

    def reference(self) -> np.ndarray:
        """θ_d of eq. 22 [rad]."""
        return self._theta0 + self._gamma * self.integral

    def set_initial_reference(self, theta0: np.ndarray) -> None:
        """Move θ_0 [rad] (a planned motion such as the hug's approach); θ_d follows continuously
        only if the caller moves it continuously."""
        self._theta0 = np.asarray(theta0, dtype=float)

    def step(self, tau_hat: np.ndarray, theta0: np.ndarray | None = None, dtheta0: np.ndarray | None = None,
             ddtheta0: np.ndarray | None = None, tau_d: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray,
                                                                                           np.ndarray]:
        """Advance one period with the estimated external torque τ̂ (m,) [N·m].

        Args:
            tau_hat: estimated external torque [N·m].
            theta0, dtheta0, ddtheta0: the planned reference θ_0 and its derivatives [rad, rad/s,
                rad/s²] for this period (None: keep θ_0, at rest).
            tau_d: desired external torque [N·m] (zero when None).

        Returns:
            θ_m [rad], θ̇_m [rad/s], θ̈_m [rad/s²], each (m,), the command for the next period.
        """
        tau_hat = np.asarray(tau_hat, dtype=float)
        if theta0 is not None:
            self._theta0 = np.asarray(theta0, dtype=float)
        d0 = np.zeros_like(tau_hat) if dtheta0 is None else np.asarray(dtheta0, dtype=float)
        dd0 = np.zeros_like(tau_hat) if ddtheta0 is None else np.asarray(ddtheta0, dtype=float)
        tau_t = (np.zeros_like(tau_hat) if tau_d is None else np.asarray(tau_d, dtype=float)) - tau_hat
        self.integral = self.integral + tau_hat * self.dt  # eq. 22
        theta_d = self.reference()
        dtheta_d = d0 + self._gamma * tau_hat
        ddtheta_d = dd0
        mag = np.abs(tau_hat)
        delta_b = (self._bs - self._bf) / np.abs(self._tmax - self._tmin) * (mag - self._tmin)
        b_base = np.where(mag < self._tmin, self._bs, np.where(mag > self._tmax, self._bf, self._bs - delta_b))
        alpha = np.where(self._alpha_on, switching_coefficient(np.degrees(self.theta_m), tau_hat, self._up, self._lo,
                                                               self._beta), 1.0)
        b = alpha * b_base  # eq. 19
        err = theta_d - self.theta_m
        self.intent = self._intent_a * self.intent + (1.0 - self._intent_a) * tau_hat
        opposing = np.sign(err * self.intent) < 0  # eq. 21's test, on the person's intent
        threshold = np.where(self.compliant, 0.5 * self._switch, self._switch)  # hysteresis
        self.compliant = opposing & (np.abs(self.intent) >= threshold)
        target = np.where(self.compliant, self._kc, self._ka)
        self.stiffness = self._intent_a * self.stiffness + (1.0 - self._intent_a) * target
        k = self.stiffness
        # backward Euler of eq. 18 in (θ_m, θ̇_m): solve for the new velocity in closed form
        h, m = self.dt, self._mass
        rhs = self.dtheta_m + h * (ddtheta_d + (k * (theta_d - self.theta_m) + b * dtheta_d - tau_t) / m)
        velocity = rhs / (1.0 + h * b / m + h * h * k / m)
        theta = np.clip(self.theta_m + h * velocity, self.lower_rad, self.upper_rad)
        velocity = (theta - self.theta_m) / h
        accel = (velocity - self.dtheta_m) / h
        self.theta_m, self.dtheta_m = theta, velocity
        self.last = {"alpha": alpha, "B": b, "K": k, "theta_d": theta_d}
        return theta.copy(), velocity.copy(), accel
