"""The sums of the closed-loop methods: instrumental variables (IDIM-IV) and the DIDIM step.

Both methods compare the measured run with a simulation of the same run (the robot's
controller tracking the recorded reference) driven by the previous estimate φ_k. The
simulation is made one layer up (:mod:`sysid.pipeline.closed_loop`); this module holds the
linear algebra, on samples preprocessed exactly as the least-squares fit preprocesses them
(:func:`processed`: the same low-pass, differentiation, parallel torque filter, trim and
decimation), so that measured and simulated regressors differ by noise and model error only.

* **IDIM-IV** (Janot, Vandanjon & Gautier, IEEE TCST 2014): the instruments Z are the
  regressor at the simulated states, Y the regressor at the measured ones. Z is built from
  noise-free states, so it is uncorrelated with the measurement noise of Y and τ while
  correlated with Y: φ = (ZᵀY)⁻¹Zᵀτ removes the bias noisy velocities and accelerations put
  into least squares. To keep the fit's bounds, prior and physical consistency the estimate is
  posed as the equivalent two-stage least squares, ``min ‖τ − Ŷφ‖²`` with ``Ŷ = Z C`` and
  ``C = (ZᵀZ)⁺ ZᵀY`` (the projection of Y on the instruments; with as many instruments as
  parameters its unconstrained minimiser is (ZᵀY)⁻¹Zᵀτ exactly), and solved by
  :func:`sysid.estimation.fit.fit_normal_equations` (:func:`iv_normal_equations`).
* **DIDIM** (Gautier, Janot & Vandanjon, IEEE TCST 2013): the output error between the
  measured torque and the simulated motor torque, ``J(φ) = Σ ‖τ − τ_s(φ)‖²``. At the
  simulated states the rigid-body identity gives ``τ_s(φ_k) = Z(φ_k) φ_k + τ_known``; the
  Gauss-Newton step takes ``∂τ_s/∂φ ≈ Z(φ_k)`` (the closed loop keeps the simulated states on
  the reference, so their sensitivity to φ is second order), so one step is the bounded,
  consistent least squares of τ on Z (:func:`simulated_normal_equations`); the cost itself is
  :func:`output_error`.

The raw sums (against the unfiltered measured torque, what the RMSEs report) are always those
of the measured regressor: a method changes the estimate, never how it is scored.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sysid.errors import InputError
from sysid.estimation.accumulate import kept_arrays
from sysid.regressor.normal_equations import NormalEquations
from sysid.regressor.regressor import Regressor, RegressorLayout  # noqa: F401 (named in docstrings)
from sysid.signals.filtering import Preprocessing
from sysid.signals.windows import Window

__all__ = ["Processed", "cross_sums", "iv_normal_equations", "measured_normal_equations", "output_error",
           "processed", "simulated_normal_equations", "torque_change"]

@dataclass(frozen=True, eq=False)
class Processed:
    """One record's preprocessed regression samples (M kept samples, n joints, nnz compact columns).

    Attributes:
        z_fit: (M, nnz) compact regressor as fitted (filtered in parallel when the torque is).
        known_fit: (M, n) known armature torque as fitted [N·m].
        tau_fit: (M, n) measured torque as fitted [N·m] (nothing subtracted).
        z_raw: (M, nnz) compact regressor at the filtered states, unfiltered itself.
        known_raw: (M, n) known armature torque at the filtered states [N·m].
        tau_raw: (M, n) raw measured torque [N·m].
    """

    z_fit: np.ndarray
    known_fit: np.ndarray
    tau_fit: np.ndarray
    z_raw: np.ndarray
    known_raw: np.ndarray
    tau_raw: np.ndarray

    def __post_init__(self) -> None:
        m = self.z_fit.shape[0]
        if m == 0:
            raise InputError("no samples kept after trimming; record longer")
        if any(a.shape[0] != m for a in (self.known_fit, self.tau_fit, self.z_raw, self.known_raw, self.tau_raw)):
            raise InputError("processed samples: every array needs the same number of rows")

    @property
    def n_samples(self) -> int:
        """Kept samples M."""
        return int(self.z_fit.shape[0])


def processed(regressor: Regressor, t: np.ndarray, q: np.ndarray, dq: np.ndarray | None, tau: np.ndarray,
              spec: Preprocessing, dt: float) -> Processed:
    """The record as the fit sees it: one window over the whole record.

    Args:
        regressor: the fitted regressor.
        t: (N,) sample times [s]; q, dq: (N, n) positions [rad] and velocities [rad/s];
            tau: (N, n) torque [N·m] (simulated runs: the measured torque, any array of the shape).
        spec: the fit's preprocessing; dt: sample time [s].

    Raises:
        InputError: fewer samples than the trim keeps.
    """
    n_total = int(np.shape(q)[0])
    trim = spec.trim_samples(dt)
    if n_total - 2 * trim < 2:
        raise InputError(f"{n_total} samples: fewer than the {2 * trim} the preprocessing trims; record longer")
    window = Window(0, n_total, trim, n_total - trim)
    return Processed(*kept_arrays(regressor, t, q, dq, tau, spec, dt, window, trim)[:6])


def cross_sums(regressor: Regressor, za: np.ndarray, zb: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per joint ``Σ A_jᵀ B_j`` (n, p, p) and ``Σ A_jᵀ τ_j`` (n, p) of two compact regressors (M, nnz)
    (each joint's block of compact columns, mapped onto its support: :class:`RegressorLayout`)."""
    n, p = regressor.n_joints, regressor.n_params
    lay = regressor.layout
    ab, at = np.zeros((n, p, p)), np.zeros((n, p))
    for j in range(n):
        cols = slice(lay.offsets[j], lay.offsets[j + 1])
        a = np.ascontiguousarray(za[:, cols])
        b = a if zb is za else np.ascontiguousarray(zb[:, cols])
        m = lay.maps[j]
        sup = lay.support[j]
        ab[j][np.ix_(sup, sup)] = m.T @ (a.T @ b) @ m
        at[j, sup] = m.T @ (a.T @ tau[:, j])
    return ab, at


def _raw_set(regressor: Regressor, measured: Processed) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    raw = measured.tau_raw - measured.known_raw
    yty, ytt = cross_sums(regressor, measured.z_raw, measured.z_raw, raw)
    return yty, ytt, np.sum(raw**2, axis=0), np.sum(raw, axis=0)


def _sums(regressor: Regressor, measured: Processed, yty, ytt, target: np.ndarray) -> NormalEquations:
    yty_raw, ytt_raw, ttt_raw, sum_raw = _raw_set(regressor, measured)
    return NormalEquations(tuple(regressor.names), tuple(regressor.robot.joints), yty, ytt, np.sum(target**2, axis=0),
                           yty_raw, ytt_raw, ttt_raw, sum_raw, measured.n_samples)


def measured_normal_equations(regressor: Regressor, measured: Processed) -> NormalEquations:
    """The least-squares sums of the measured samples (what OLS fits, as this module preprocesses)."""
    target = measured.tau_fit - measured.known_fit
    yty, ytt = cross_sums(regressor, measured.z_fit, measured.z_fit, target)
    return _sums(regressor, measured, yty, ytt, target)


def iv_normal_equations(regressor: Regressor, measured: list[Processed], simulated: list[Processed]) -> NormalEquations:
    """The two-stage least-squares sums of IDIM-IV over several records (module docstring).

    Args:
        measured: each record's measured samples; simulated: the same records simulated with the
            previous estimate, preprocessed alike (same rows).

    Raises:
        InputError: lists of different lengths, or records of different sample counts.
    """
    if len(measured) != len(simulated) or any(m.n_samples != s.n_samples for m, s in zip(measured, simulated)):
        raise InputError("IDIM-IV: every measured record needs its simulation, sample for sample")
    parts = []
    for m, s in zip(measured, simulated):
        target = m.tau_fit - m.known_fit
        zz, zt = cross_sums(regressor, s.z_fit, s.z_fit, target)
        zy, _ = cross_sums(regressor, s.z_fit, m.z_fit, target)
        parts.append((zz, zy, zt, target))
    zz_all = sum(p[0] for p in parts).sum(axis=0)
    zy_all = sum(p[1] for p in parts).sum(axis=0)
    d = np.sqrt(np.maximum(np.diag(zz_all), 0.0))
    d = np.where(d > 0, 1.0 / np.where(d > 0, d, 1.0), 0.0)  # Jacobi scaling before the pseudo-inverse
    c = d[:, None] * (np.linalg.pinv(zz_all * np.outer(d, d), rcond=1e-12, hermitian=True) @ (d[:, None] * zy_all))
    out = None
    for (zz, _, zt, target), m in zip(parts, measured):
        yty = np.matmul(c.T, np.matmul(zz, c))  # (Z C)ᵀ (Z C) per joint
        ytt = zt @ c  # (n, p): Cᵀ Zᵀ τ per joint
        ne = _sums(regressor, m, yty, ytt, target)
        out = ne if out is None else out + ne
    return out


def simulated_normal_equations(regressor: Regressor, measured: list[Processed],
                               simulated: list[Processed]) -> NormalEquations:
    """The DIDIM Gauss-Newton step's sums: the measured torque (minus the simulation's known
    torque) regressed on the simulated regressor, over several records."""
    if len(measured) != len(simulated) or any(m.n_samples != s.n_samples for m, s in zip(measured, simulated)):
        raise InputError("DIDIM: every measured record needs its simulation, sample for sample")
    out = None
    for m, s in zip(measured, simulated):
        target = m.tau_fit - s.known_fit
        yty, ytt = cross_sums(regressor, s.z_fit, s.z_fit, target)
        ne = _sums(regressor, m, yty, ytt, target)
        out = ne if out is None else out + ne
    return out


def output_error(regressor: Regressor, measured: list[Processed], simulated: list[Processed], phi: np.ndarray) -> float:
    """DIDIM's cost ``Σ ‖τ − τ_s(φ)‖²`` [N²·m²] over the kept samples, τ_s(φ) = Z(φ)φ + τ_known of
    the simulation made with φ itself (both as fitted: filtered alike)."""
    lay = regressor.layout
    phi = np.asarray(phi, dtype=float)
    total = 0.0
    for m, s in zip(measured, simulated):
        for j in range(regressor.n_joints):
            coef = lay.maps[j] @ phi[lay.support[j]]  # row j of Y·φ from its compact columns
            tau_s = s.z_fit[:, lay.offsets[j]:lay.offsets[j + 1]] @ coef + s.known_fit[:, j]
            total += float(np.sum((m.tau_fit[:, j] - tau_s) ** 2))
    return total


def torque_change(ne: NormalEquations, phi_new: np.ndarray, phi_old: np.ndarray) -> float:
    """Relative RMS change of the predicted torque between two estimates, ``‖Y Δφ‖ / ‖Y φ_old‖``
    on the measured regressor of ``ne`` (raw set): the methods' convergence measure, free of units."""
    a = ne.yty_raw.sum(axis=0)
    delta = np.asarray(phi_new, dtype=float) - np.asarray(phi_old, dtype=float)
    num = float(delta @ a @ delta)
    den = float(phi_old @ a @ phi_old)
    return float(np.sqrt(max(num, 0.0) / max(den, 1e-300)))
