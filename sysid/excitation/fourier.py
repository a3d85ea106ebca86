"""The excitation trajectory of the EveR6 paper: a finite Fourier series per joint (eq. 8–10).

For joint i, with fundamental frequency ω_f, N harmonics, coefficients a_l, b_l and offset
q_i0 (Swevers et al. 1997)::

    q_i(t)   = Σ_l  a_l/(ω_f l) sin(ω_f l t) − b_l/(ω_f l) cos(ω_f l t) + q_i0     (8)
    q̇_i(t)  = Σ_l  a_l cos(ω_f l t) + b_l sin(ω_f l t)                            (9)
    q̈_i(t)  = Σ_l  ω_f l (b_l cos(ω_f l t) − a_l sin(ω_f l t))                    (10)

The series is periodic with period 2π/ω_f and its mean position is q_i0.

**Unit of a_l and b_l.** Eq. 9 makes a_l and b_l velocity amplitudes, but the paper does not
say in which unit. Table 1 (joint ranges in degrees, 110° driving range, q_i0 = 10°, 40°,
40°) decides it. With Table 2 (a = b = [15, −10, 15, 15, −10], ω_f = 1.57 rad/s) the position
swing about q_i0 is at most Σ_l √(a_l² + b_l²)/(ω_f l) = √2·30.75/1.57 ≈ 27.7 units:

* read as **deg/s**: ±28° about q_i0, i.e. −18…38° for joint 1 (range −30…80°) and 12…68° for
  joints 2 and 4 (range 0…110°) — inside every range, using half of the driving range, with
  peak speed ≈ 1.6 rad/s and peak acceleration ≈ 7.3 rad/s²: plausible for 100:1 harmonic drives;
* read as rad/s: ±27.7 rad = ±1590°, fourteen times the whole driving range — absurd.

So sysid reads Table 2 in deg/s and converts to rad/s at the edge (:mod:`sysid.excitation.presets`);
inside the library a, b are rad/s, q0 rad, ω_f rad/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sysid.errors import InputError

__all__ = ["FourierSeries", "fourier_basis", "coefficient_vector"]


def _frozen(array: np.ndarray) -> np.ndarray:
    out = np.array(array, dtype=float, copy=True)
    out.setflags(write=False)
    return out


def fourier_basis(t: np.ndarray, omega_f: float, n_harmonics: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The series of eq. 8–10 as linear maps of one joint's coefficient vector.

    The coefficient vector of a joint is ``c = [a_1..a_N, b_1..b_N, q0]`` (see
    :func:`coefficient_vector`), so ``q(t) = Bq @ c`` and so on.

    Args:
        t: (M,) series time [s].
        omega_f: fundamental frequency [rad/s].
        n_harmonics: N.

    Returns:
        Bq, Bdq, Bddq, each (M, 2N + 1): position [rad], velocity [rad/s] and acceleration
        [rad/s²] per unit coefficient.
    """
    t = np.asarray(t, dtype=float).reshape(-1)
    w = omega_f * np.arange(1, n_harmonics + 1)  # (N,) ω_f·l
    phase = np.outer(t, w)
    s, c = np.sin(phase), np.cos(phase)
    m = t.shape[0]
    bq = np.hstack([s / w, -c / w, np.ones((m, 1))])
    bdq = np.hstack([c, s, np.zeros((m, 1))])
    bddq = np.hstack([-w * s, w * c, np.zeros((m, 1))])
    return bq, bdq, bddq


def coefficient_vector(a: np.ndarray, b: np.ndarray, q0: np.ndarray) -> np.ndarray:
    """Per joint ``[a_1..a_N, b_1..b_N, q0]``: shape (n, 2N + 1) from a, b (n, N) and q0 (n,)."""
    return np.hstack([np.asarray(a, float), np.asarray(b, float), np.asarray(q0, float)[:, None]])


@dataclass(frozen=True)
class FourierSeries:
    """Eq. 8–10 for n joints sharing one fundamental frequency and harmonic count.

    Attributes:
        omega_f: fundamental frequency ω_f [rad/s] (> 0).
        a: (n, N) cosine amplitudes of the velocity, a_l of eq. 9 [rad/s].
        b: (n, N) sine amplitudes of the velocity, b_l of eq. 9 [rad/s].
        q0: (n,) offsets q_i0, the mean positions [rad].
    """

    omega_f: float
    a: np.ndarray
    b: np.ndarray
    q0: np.ndarray

    def __post_init__(self) -> None:
        a, b, q0 = (np.asarray(x, dtype=float) for x in (self.a, self.b, self.q0))
        if not (math.isfinite(self.omega_f) and self.omega_f > 0.0):
            raise InputError(f"omega_f must be a finite frequency > 0 rad/s, got {self.omega_f!r}; "
                             "pass e.g. --omega-f 1.57")
        if a.ndim != 2 or a.shape[1] < 1 or b.shape != a.shape:
            raise InputError(f"a and b must both have shape (n, N) with N >= 1, got {a.shape} and {b.shape}")
        if q0.shape != (a.shape[0],):
            raise InputError(f"q0 must have shape ({a.shape[0]},) (one offset per joint), got {q0.shape}")
        if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b)) and np.all(np.isfinite(q0))):
            raise InputError("Fourier coefficients and offsets must be finite numbers")
        object.__setattr__(self, "omega_f", float(self.omega_f))
        object.__setattr__(self, "a", _frozen(a))
        object.__setattr__(self, "b", _frozen(b))
        object.__setattr__(self, "q0", _frozen(q0))

    @classmethod
    def from_vector(cls, omega_f: float, coefficients: np.ndarray) -> FourierSeries:
        """The series of per-joint coefficient vectors (n, 2N + 1), see :func:`coefficient_vector`."""
        c = np.asarray(coefficients, dtype=float)
        if c.ndim != 2 or c.shape[1] < 3 or c.shape[1] % 2 == 0:
            raise InputError(f"coefficients must have shape (n, 2N + 1), got {c.shape}")
        n_h = (c.shape[1] - 1) // 2
        return cls(omega_f, c[:, :n_h], c[:, n_h: 2 * n_h], c[:, -1])

    @property
    def n_joints(self) -> int:
        """Number of joints n."""
        return self.a.shape[0]

    @property
    def n_harmonics(self) -> int:
        """Number of harmonics N."""
        return self.a.shape[1]

    @property
    def period(self) -> float:
        """Period 2π/ω_f [s]."""
        return 2.0 * math.pi / self.omega_f

    def vector(self) -> np.ndarray:
        """Per-joint coefficient vectors ``[a, b, q0]``, shape (n, 2N + 1)."""
        return coefficient_vector(self.a, self.b, self.q0)

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Eq. 8–10 at series times t.

        Args:
            t: (M,) series time [s].

        Returns:
            q [rad], dq [rad/s], ddq [rad/s²], each (M, n).
        """
        bq, bdq, bddq = fourier_basis(t, self.omega_f, self.n_harmonics)
        c = self.vector().T  # (2N + 1, n)
        return bq @ c, bdq @ c, bddq @ c

    def scaled(self, factor: float) -> FourierSeries:
        """The same series with every amplitude a_l, b_l multiplied by ``factor`` (offsets kept)."""
        return FourierSeries(self.omega_f, self.a * factor, self.b * factor, self.q0)

    def to_dict(self, joints: tuple[str, ...]) -> dict:
        """JSON-friendly: ω_f, N and per joint a_l, b_l [rad/s] (and deg/s), q0 [rad] (and deg)."""
        if len(joints) != self.n_joints:
            raise InputError(f"{len(joints)} joint names for a series of {self.n_joints} joints")
        return {
            "omega_f": self.omega_f,
            "n_harmonics": self.n_harmonics,
            "period_s": self.period,
            "joints": {
                name: {"a": self.a[i].tolist(), "b": self.b[i].tolist(), "q0": float(self.q0[i]),
                       "a_deg_s": np.degrees(self.a[i]).tolist(), "b_deg_s": np.degrees(self.b[i]).tolist(),
                       "q0_deg": math.degrees(self.q0[i])}
                for i, name in enumerate(joints)
            },
        }
