"""Per-joint drive data: motor, nominal friction and limits.

A joint of a current-controlled robot is described, beyond its URDF, by the motor that
drives it (gear ratio N, torque constant K, rotor inertia, current limit), the nominal
friction of its gearing, and the limits a trajectory must respect. These are the values the
motors YAML holds; :mod:`sysid.model.motors_yaml` reads them.

Joint torque from motor current is eq. 6 of the EveR6 paper, ``tau = N * K * I``: the one
implementation is :func:`torque_from_current` (and its inverse :func:`current_from_torque`), with
``N·K`` from :attr:`MotorSpec.torque_per_amp`; every conversion in sysid goes through them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sysid.errors import JointMismatchError, MotorSpecError

__all__ = ["MotorSpec", "FrictionSpec", "JointLimits", "torque_from_current", "current_from_torque"]


def _gains(values: np.ndarray, torque_per_amp: np.ndarray | float) -> np.ndarray:
    nk = np.asarray(torque_per_amp, dtype=float)
    if nk.ndim == 1 and values.ndim >= 1 and values.shape[-1] != nk.shape[0]:
        raise JointMismatchError(f"{values.shape[-1]} columns for {nk.shape[0]} joints' N·K; give one column "
                                 "per identified joint, in the robot's joint order")
    return nk


def torque_from_current(current: np.ndarray | float, torque_per_amp: np.ndarray | float) -> np.ndarray:
    """Eq. 6: motor-side joint torque ``τ = N·K·I`` [N·m].

    Args:
        current: motor currents I [A]: (N, n) samples, (n,) one tick, or a scalar.
        torque_per_amp: N·K [N·m/A]: (n,) per joint (:meth:`sysid.model.RobotSpec.torque_per_amp`)
            or a scalar (:attr:`MotorSpec.torque_per_amp`).

    Returns:
        τ [N·m], the broadcast shape of the two.

    Raises:
        JointMismatchError: the last axis of ``current`` is not one per joint.
    """
    current = np.asarray(current, dtype=float)
    return current * _gains(current, torque_per_amp)


def current_from_torque(torque: np.ndarray | float, torque_per_amp: np.ndarray | float) -> np.ndarray:
    """Eq. 6 inverted: the motor current ``I = τ / (N·K)`` [A] that gives joint torque τ.

    Args:
        torque: joint torques τ [N·m]: (N, n), (n,) or a scalar.
        torque_per_amp: N·K [N·m/A], (n,) or a scalar (see :func:`torque_from_current`).

    Raises:
        JointMismatchError: the last axis of ``torque`` is not one per joint.
    """
    torque = np.asarray(torque, dtype=float)
    return torque / _gains(torque, torque_per_amp)


def _finite_positive(value: float, what: str, where: str) -> None:
    if not (math.isfinite(value) and value > 0.0):
        raise MotorSpecError(f"{where}: {what} must be a positive number, got {value!r}; fix the motors file")


@dataclass(frozen=True)
class MotorSpec:
    """The motor and gear of one joint.

    Attributes:
        gear_ratio: N, motor turns per joint turn (> 0, e.g. 100 for 100:1).
        torque_constant: K [N·m/A] of the motor (> 0).
        rotor_inertia: rotor inertia [kg·m²] on the motor side (>= 0).
        current_limit: largest allowed current magnitude [A] (> 0, may be inf).
        joint: name of the joint, used in error messages.
    """

    gear_ratio: float
    torque_constant: float
    rotor_inertia: float = 0.0
    current_limit: float = math.inf
    joint: str = "?"

    def __post_init__(self) -> None:
        where = f"motor of joint {self.joint!r}"
        _finite_positive(float(self.gear_ratio), "gear_ratio", where)
        _finite_positive(float(self.torque_constant), "torque_constant [N·m/A]", where)
        if not (math.isfinite(self.rotor_inertia) and self.rotor_inertia >= 0.0):
            raise MotorSpecError(
                f"{where}: rotor_inertia [kg·m²] must be >= 0, got {self.rotor_inertia!r}; fix the motors file"
            )
        if not (self.current_limit > 0.0):
            raise MotorSpecError(
                f"{where}: current_limit [A] must be > 0, got {self.current_limit!r}; fix the motors file"
            )

    @property
    def torque_per_amp(self) -> float:
        """N·K [N·m/A]: joint-side torque per ampere of motor current (eq. 6)."""
        return self.gear_ratio * self.torque_constant

    @property
    def armature(self) -> float:
        """Rotor inertia reflected to the joint, N²·J_rotor [kg·m²]."""
        return self.gear_ratio**2 * self.rotor_inertia

    @property
    def torque_limit(self) -> float:
        """Joint torque at the current limit, N·K·I_max [N·m] (inf if unlimited)."""
        return float(torque_from_current(self.current_limit, self.torque_per_amp))


@dataclass(frozen=True)
class FrictionSpec:
    """Nominal joint friction: ``tau_f = viscous*dq + coulomb*s(dq) + offset + load_coulomb*s(dq)*|g(q)|``.

    Attributes:
        viscous: viscous coefficient [N·m·s/rad] (>= 0).
        coulomb: Coulomb level [N·m] (>= 0).
        offset: constant torque offset [N·m] (any sign; current-sensor bias).
        load_coulomb: load-dependent Coulomb coefficient [N·m/N·m] (>= 0), per N·m of the nominal
            gravity torque (the ``fl`` term of :mod:`sysid.regressor.friction`).
    """

    viscous: float = 0.0
    coulomb: float = 0.0
    offset: float = 0.0
    load_coulomb: float = 0.0

    def __post_init__(self) -> None:
        for name in ("viscous", "coulomb", "load_coulomb"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise MotorSpecError(f"friction {name} must be a finite number >= 0, got {value!r}; fix the motors file")
        if not math.isfinite(self.offset):
            raise MotorSpecError(f"friction offset must be finite, got {self.offset!r}; fix the motors file")


@dataclass(frozen=True)
class JointLimits:
    """Limits of one joint, SI units.

    Attributes:
        lower: lowest position [rad].
        upper: highest position [rad].
        velocity: largest speed magnitude [rad/s] (> 0, may be inf).
        acceleration: largest acceleration magnitude [rad/s²] (> 0, may be inf).
        torque: largest joint torque magnitude [N·m] (> 0, may be inf).
        joint: name of the joint, used in error messages.
    """

    lower: float
    upper: float
    velocity: float = math.inf
    acceleration: float = math.inf
    torque: float = math.inf
    joint: str = "?"

    def __post_init__(self) -> None:
        if not (self.lower < self.upper):
            raise MotorSpecError(
                f"joint {self.joint!r}: position limits must satisfy lower < upper, "
                f"got [{self.lower!r}, {self.upper!r}] rad; fix the URDF or the motors file"
            )
        for name in ("velocity", "acceleration", "torque"):
            value = getattr(self, name)
            if not (value > 0.0):
                raise MotorSpecError(
                    f"joint {self.joint!r}: {name} limit must be > 0, got {value!r}; fix the URDF or the motors file"
                )

    def as_dict(self) -> dict[str, float]:
        """The limits as a JSON-friendly dict (inf becomes None)."""
        out = {}
        for key in ("lower", "upper", "velocity", "acceleration", "torque"):
            value = float(getattr(self, key))
            out[key] = value if math.isfinite(value) else None
        return out
