"""Normal equations accumulated chunk by chunk, so memory does not grow with the log.

For joint j and samples k the fit needs only sums: ``A_j = Σ_k Y_jkᵀ Y_jk`` (p × p),
``b_j = Σ_k Y_jkᵀ τ_jk``, ``c_j = Σ_k τ_jk²`` and the count. Kept per joint, they give the
per-joint residual ``SSR_j(φ) = c_j − 2 φᵀ b_j + φᵀ A_j φ`` for any φ, hence per-joint noise
variances and weighted least squares without a second pass over the data.

Two sets are kept: the *fit* set (the regressor and torque as fitted, filtered in parallel
when preprocessing says so) and the *raw* set (the regressor at the filtered states against
the raw measured torque), which gives the RMSE against the measurement exactly.

:func:`normal_equations_of` is a pure function of arrays: chunks can run in worker processes
or on a distributed engine and be added with ``+``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sysid.errors import InputError
from sysid.regressor.regressor import RegressorLayout

__all__ = ["POOLED", "NormalEquations", "compact_normal_equations", "normal_equations_of", "summed"]

#: The joint name of :meth:`NormalEquations.pooled` sums.
POOLED = "(all joints)"


@dataclass(frozen=True)
class NormalEquations:
    """Per-joint sufficient statistics of a linear regression of joint torques.

    Attributes:
        names: the p parameter names (columns).
        joints: the n joint names (rows).
        yty: (n, p, p) Σ Yᵀ Y per joint, as fitted.
        ytt: (n, p) Σ Yᵀ τ per joint (τ minus known torques, as fitted).
        ttt: (n,) Σ τ² per joint, as fitted.
        yty_raw: (n, p, p) Σ Yᵀ Y per joint of the unfiltered regressor.
        ytt_raw: (n, p) Σ Yᵀ τ_raw per joint (unfiltered measured torque minus known torques).
        ttt_raw: (n,) Σ τ_raw² per joint.
        sum_raw: (n,) Σ τ_raw per joint (for the normalised RMSE).
        n_samples: number of samples (each contributes one row per joint).
    """

    names: tuple[str, ...]
    joints: tuple[str, ...]
    yty: np.ndarray
    ytt: np.ndarray
    ttt: np.ndarray
    yty_raw: np.ndarray
    ytt_raw: np.ndarray
    ttt_raw: np.ndarray
    sum_raw: np.ndarray
    n_samples: int

    def __post_init__(self) -> None:
        n, p = len(self.joints), len(self.names)
        shapes = {"yty": (n, p, p), "ytt": (n, p), "ttt": (n,), "yty_raw": (n, p, p), "ytt_raw": (n, p), "ttt_raw": (n,), "sum_raw": (n,)}
        for key, shape in shapes.items():
            if np.shape(getattr(self, key)) != shape:
                raise InputError(f"NormalEquations.{key} must have shape {shape}, got {np.shape(getattr(self, key))}")

    @classmethod
    def zeros(cls, names: tuple[str, ...], joints: tuple[str, ...]) -> NormalEquations:
        """Empty sums."""
        n, p = len(joints), len(names)
        return cls(tuple(names), tuple(joints), np.zeros((n, p, p)), np.zeros((n, p)), np.zeros(n),
                   np.zeros((n, p, p)), np.zeros((n, p)), np.zeros(n), np.zeros(n), 0)

    def __add__(self, other: NormalEquations) -> NormalEquations:
        if (self.names, self.joints) != (other.names, other.joints):
            raise InputError("cannot add normal equations of different parameters or joints")
        yty = self.yty + other.yty
        shared = self.yty_raw is self.yty and other.yty_raw is other.yty  # unfiltered regression: one Gram, kept once
        return NormalEquations(self.names, self.joints, yty, self.ytt + other.ytt,
                               self.ttt + other.ttt, yty if shared else self.yty_raw + other.yty_raw,
                               self.ytt_raw + other.ytt_raw, self.ttt_raw + other.ttt_raw,
                               self.sum_raw + other.sum_raw, self.n_samples + other.n_samples)

    def select(self, names: tuple[str, ...]) -> NormalEquations:
        """The sums of a regressor made of some of these columns (a friction candidate of a wider model).

        Raises:
            InputError: a name that is not a column here.
        """
        missing = [n for n in names if n not in self.names]
        if missing:
            raise InputError(f"normal equations hold no column {missing[:3]}; accumulate with a model that has them")
        idx = np.array([self.names.index(n) for n in names], dtype=int)
        grid = np.ix_(np.arange(len(self.joints)), idx, idx)
        return NormalEquations(tuple(names), self.joints, self.yty[grid], self.ytt[:, idx], self.ttt,
                               self.yty_raw[grid], self.ytt_raw[:, idx], self.ttt_raw, self.sum_raw, self.n_samples)

    def pooled(self) -> NormalEquations:
        """The sums over all joints as one row (joint ``POOLED``): what a total residual needs.

        ``ssr(phi).sum()``, ``weighted()`` (unit weights) and :meth:`select` of the result equal
        those of ``self`` to rounding, in 1/n of the memory (12-joint ever6: 0.32 MB against
        3.8 MB). Cross-validation folds that are only scored in total keep this form; per-joint
        noise weights, RMSEs and :func:`sysid.estimation.select.cv_joint_rmse` need the rows.
        """
        def total(x: np.ndarray) -> np.ndarray:
            return np.sum(x, axis=0, keepdims=True)

        yty = total(self.yty)
        yty_raw = yty if self.yty_raw is self.yty else total(self.yty_raw)
        return NormalEquations(self.names, (POOLED,), yty, total(self.ytt), total(self.ttt), yty_raw,
                               total(self.ytt_raw), total(self.ttt_raw), total(self.sum_raw), self.n_samples)

    def weighted(self, weights: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, float]:
        """Total ``(A, b, c)`` with per-joint weights w (n,) (ones when None): Σ w_j A_j, ..."""
        w = np.ones(len(self.joints)) if weights is None else np.asarray(weights, dtype=float)
        return (np.einsum("j,jpq->pq", w, self.yty), w @ self.ytt, float(w @ self.ttt))

    def ssr(self, phi: np.ndarray, raw: bool = False) -> np.ndarray:
        """Per-joint residual sum of squares [N²·m²] of parameters phi (p,), shape (n,)."""
        phi = np.asarray(phi, dtype=float)
        a, b, c = (self.yty_raw, self.ytt_raw, self.ttt_raw) if raw else (self.yty, self.ytt, self.ttt)
        quad = np.einsum("p,jpq,q->j", phi, a, phi)
        return np.maximum(c - 2.0 * b @ phi + quad, 0.0)

    def ssr_many(self, phis: np.ndarray, raw: bool = False) -> np.ndarray:
        """:meth:`ssr` of each row of phis (W, p) at once (one product per joint), shape (W, n)."""
        phis = np.atleast_2d(np.asarray(phis, dtype=float))
        a, b, c = (self.yty_raw, self.ytt_raw, self.ttt_raw) if raw else (self.yty, self.ytt, self.ttt)
        quad = np.einsum("wp,jpw->wj", phis, np.matmul(a, phis.T))
        return np.maximum(c[None, :] - 2.0 * phis @ b.T + quad, 0.0)

    def rmse(self, phi: np.ndarray, raw: bool = True) -> np.ndarray:
        """Per-joint torque RMSE [N·m], shape (n,); against the raw measured torque by default."""
        if self.n_samples == 0:
            raise InputError("no samples accumulated")
        return np.sqrt(self.ssr(phi, raw) / self.n_samples)

    def raw_std(self) -> np.ndarray:
        """Standard deviation of each joint's raw torque (minus known torque) [N·m], shape (n,)."""
        mean = self.sum_raw / self.n_samples
        return np.sqrt(np.maximum(self.ttt_raw / self.n_samples - mean**2, 0.0))


def summed(parts: Sequence[NormalEquations]) -> NormalEquations:
    """The sum of one or more normal equations of the same columns and joints, in order.

    Raises:
        InputError: no parts.
    """
    if not parts:
        raise InputError("summed: expected at least one set of normal equations, got none")
    total = parts[0]
    for part in parts[1:]:
        total = total + part
    return total


def _gram(y: np.ndarray) -> np.ndarray:
    """Per-joint Σ_k Y_kjᵀ Y_kj of y (M, n, p) -> (n, p, p).

    The joint axis is moved first into a contiguous copy: BLAS on the strided slices
    ``y[:, j, :]`` is an order of magnitude slower.
    """
    yt = np.ascontiguousarray(np.swapaxes(y, 0, 1))  # (n, M, p)
    return np.matmul(np.swapaxes(yt, 1, 2), yt)


def normal_equations_of(names: tuple[str, ...], joints: tuple[str, ...], y_fit: np.ndarray, tau_fit: np.ndarray,
                        y_raw: np.ndarray, tau_raw: np.ndarray) -> NormalEquations:
    """Normal equations of one chunk.

    Args:
        names, joints: parameter and joint names.
        y_fit: (M, n, p) regressor as fitted; tau_fit: (M, n) torque as fitted [N·m].
        y_raw: (M, n, p) regressor at the (filtered) states, not filtered itself (may be
            ``y_fit`` itself); tau_raw: (M, n) raw measured torque [N·m]. Known torques must
            already be subtracted from both torques.
    """
    yty = _gram(y_fit)
    yty_raw = yty if y_raw is y_fit else _gram(y_raw)
    return NormalEquations(tuple(names), tuple(joints), yty, np.einsum("kjp,kj->jp", y_fit, tau_fit),
                           np.sum(tau_fit**2, axis=0), yty_raw, np.einsum("kjp,kj->jp", y_raw, tau_raw),
                           np.sum(tau_raw**2, axis=0), np.sum(tau_raw, axis=0), int(tau_fit.shape[0]))


#: Multiply-adds of one BLAS product kept below OpenBLAS's threading threshold (~2.6e5): on a
#: busy machine its threads wait for cores and a 1 ms product can take 30 ms (measured on a
#: loaded 2-core machine), and parallel workers each starting threads oversubscribe it.
_SINGLE_THREAD_MACS = 200_000


def _joint_sums(layout: RegressorLayout, z: np.ndarray, tau: np.ndarray, j: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Joint j's (Σ YᵀY, Σ Yᵀτ) on its support ``layout.support[j]``: its own compact columns only,
    in single-threaded slices, mapped back to the standard parameters; and that support."""
    lo, hi = int(layout.offsets[j]), int(layout.offsets[j + 1])
    r = hi - lo
    gram, rhs = np.zeros((r, r)), np.zeros(r)
    step = max(16, _SINGLE_THREAD_MACS // max(r * r, 1))
    for k in range(0, z.shape[0], step):
        block = z[k:k + step, lo:hi]
        gram += block.T @ block
        rhs += block.T @ tau[k:k + step, j]
    m = layout.maps[j]  # Y_j[:, support] = Z_j @ m
    if layout.reduced:
        gram, rhs = m.T @ gram @ m, m.T @ rhs
    return gram, rhs, layout.support[j]


def _compact_sums(layout: RegressorLayout, z: np.ndarray, tau: np.ndarray, p: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-joint (Σ YᵀY, Σ Yᵀτ) of a compact regressor z (M, nnz), shapes (n, p, p) and (n, p)."""
    n = len(layout.columns)
    yty, ytt = np.zeros((n, p, p)), np.zeros((n, p))
    square = layout.square_index(p)
    for j in range(n):
        gram, rhs, cols = _joint_sums(layout, z, tau, j)
        yty[j].reshape(-1)[square[j]] = gram.reshape(-1)
        ytt[j, cols] = rhs
    return yty, ytt


def _pooled_compact_sums(layout: RegressorLayout, z: np.ndarray, tau: np.ndarray, p: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_compact_sums` summed over the joints: shapes (1, p, p) and (1, p), each joint's
    product added on its own support (no (n, p, p) array to fill and sum)."""
    yty, ytt = np.zeros((1, p, p)), np.zeros((1, p))
    square, flat = layout.square_index(p), yty.reshape(-1)  # a view: the sums land in yty
    for j in range(len(layout.columns)):
        gram, rhs, cols = _joint_sums(layout, z, tau, j)
        flat[square[j]] += gram.reshape(-1)
        ytt[0, cols] += rhs
    return yty, ytt


def compact_normal_equations(names: tuple[str, ...], joints: tuple[str, ...], layout: RegressorLayout,
                             z_fit: np.ndarray, tau_fit: np.ndarray, z_raw: np.ndarray,
                             tau_raw: np.ndarray, pooled: bool = False) -> NormalEquations:
    """:func:`normal_equations_of` from compact regressors (:meth:`Regressor.compact`).

    Each joint's Gram product runs over its own r_j compact columns only and is mapped back
    to the standard parameters with the layout's maps, ``A_j = M_jᵀ (Z_jᵀ Z_j) M_j`` on the
    row's support: the same sums as the whole regressor gives, to rounding (relative 1e-13).

    Args:
        names, joints: parameter and joint names.
        layout: the compact layout of the regressor.
        z_fit: (M, nnz) compact regressor as fitted; tau_fit: (M, n) torque as fitted [N·m].
        z_raw: (M, nnz) compact regressor at the states, unfiltered (may be ``z_fit``);
            tau_raw: (M, n) raw measured torque [N·m]. Known torques already subtracted.
        pooled: the sums over all joints as one row (joint ``POOLED``), as
            :meth:`NormalEquations.pooled` gives them (to rounding), built so directly.
    """
    p = len(names)
    sums = _pooled_compact_sums if pooled else _compact_sums
    yty, ytt = sums(layout, z_fit, tau_fit, p)
    if z_raw is z_fit:
        yty_raw, ytt_raw = yty, (ytt if tau_raw is tau_fit else sums(layout, z_raw, tau_raw, p)[1])
    else:
        yty_raw, ytt_raw = sums(layout, z_raw, tau_raw, p)
    if pooled:
        def total(x: np.ndarray) -> np.ndarray:  # (M, n) -> (1,): the joints' sums, summed
            return np.sum(x, axis=0).sum(keepdims=True)

        return NormalEquations(tuple(names), (POOLED,), yty, ytt, total(tau_fit**2), yty_raw, ytt_raw,
                               total(tau_raw**2), total(tau_raw), int(tau_fit.shape[0]))
    return NormalEquations(tuple(names), tuple(joints), yty, ytt, np.sum(tau_fit**2, axis=0), yty_raw, ytt_raw,
                           np.sum(tau_raw**2, axis=0), np.sum(tau_raw, axis=0), int(tau_fit.shape[0]))
