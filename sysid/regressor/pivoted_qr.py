"""QR with column pivoting in numpy: LAPACK's ``dgeqp3`` step for step, without importing scipy.

The base parameters (:mod:`sysid.regressor.base`) need one pivoted QR per regressor. Through
``scipy.linalg.qr(..., pivoting=True)`` it cost the fit's process 0.15-0.3 s of scipy imports
for a 10 ms factorisation. This module follows LAPACK's unblocked ``dlaqp2`` (all ``dgeqp3``
runs up to 128 columns; beyond, it starts with the blocked ``dlaqps``, which pivots alike up to
rounding), so that it chooses the same pivots:

* pivot: the first column of largest partial norm (``idamax``), swapped into place with its
  partial norms (later ties are resolved in the swapped order, as LAPACK does);
* Householder reflector as ``dlarfg`` (β = -sign(α)·hypot(α, ‖x‖), τ = (β-α)/β, v = x/(α-β))
  applied as ``dlarf`` (the trailing zero rows of v and zero columns of the block skipped);
* partial norms downdated as in LAPACK Working Note 176 and recomputed when the downdate
  loses more than half the digits (``temp2 <= sqrt(eps)``);
* norms summed in extended precision (``np.longdouble``), as OpenBLAS's x86-64 ``dnrm2``
  accumulates in the x87 registers. This matters: the base-parameter regressor's columns are
  scaled to unit norm, so the first pivot is chosen among norms equal to within rounding
  (where ``np.longdouble`` is plain double, as on Windows or Apple silicon, the sums are too,
  and that platform's BLAS rounds differently as well: its first pivot may differ from x86-64's).

``dlarfg``'s rescaling of reflectors below the underflow threshold is left out (the columns
here are of unit norm).

Measured, the base columns agree wherever LAPACK's choice is not a tie (125 of 150 robot ×
friction-set models, single-threaded OpenBLAS 0.3.30 on x86-64): where two candidate columns have
residual norms equal to the last bits (columns whose remainders are collinear, e.g. two links'
first moments about one axis), either choice spans the same space and LAPACK's own choice
depends on its BLAS kernel's rounding (it changes with the BLAS thread count on some robots).
tests/regressor/test_pivoted_qr.py compares the two on every bundled robot and friction set and
on the example-robot-data arms.
"""

from __future__ import annotations

import numpy as np

__all__ = ["pivoted_qr"]

#: LAPACK's threshold for recomputing a downdated partial norm (``tol3z = sqrt(eps)``).
_TOL3Z: float = float(np.sqrt(np.finfo(float).eps))


def _norm(x: np.ndarray) -> float:
    """‖x‖ accumulated in extended precision and rounded once (OpenBLAS x86-64 ``dnrm2``)."""
    return float(np.sqrt(np.sum(np.square(x.astype(np.longdouble)))))


def _hypot(x: float, y: float) -> float:
    """LAPACK's ``dlapy2``: sqrt(x² + y²) without overflow, rounded as LAPACK rounds it."""
    w, z = max(abs(x), abs(y)), min(abs(x), abs(y))
    return w if z == 0.0 else w * float(np.sqrt(1.0 + (z / w) ** 2))


def pivoted_qr(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Householder QR with column pivoting, ``a[:, perm] = Q @ R`` (Q is not formed).

    Args:
        a: (m, p) matrix.

    Returns:
        ``(r_diag, perm)``: (min(m, p),) the diagonal of R (signed, non-increasing in
        magnitude up to rounding) and (p,) the column permutation, as ``scipy.linalg.qr(a,
        pivoting=True)`` gives them.
    """
    a = np.array(a, dtype=float, order="F")  # a working copy, columns contiguous like LAPACK's
    m, p = a.shape
    k = min(m, p)
    perm = np.arange(p)
    vn1 = np.sqrt(np.sum(np.square(a.astype(np.longdouble)), axis=0)).astype(float)  # partial norms
    vn2 = vn1.copy()  # the norms they were last computed at
    diag = np.zeros(k)
    work = np.empty_like(a)
    for i in range(k):
        pvt = i + int(np.argmax(vn1[i:]))  # first maximum, as idamax
        if pvt != i:
            a[:, [i, pvt]] = a[:, [pvt, i]]
            perm[[i, pvt]] = perm[[pvt, i]]
            vn1[pvt], vn2[pvt] = vn1[i], vn2[i]
        alpha = float(a[i, i])
        x = a[i + 1:, i]
        xnorm = _norm(x) if x.size else 0.0
        tau, beta = 0.0, alpha
        if xnorm != 0.0:
            beta = -float(np.copysign(_hypot(alpha, xnorm), alpha))
            tau = (beta - alpha) / beta
            x *= 1.0 / (alpha - beta)
        diag[i] = beta
        if i == p - 1:
            break
        a[i, i] = beta
        if tau != 0.0:
            v = a[i:, i].copy()
            v[0] = 1.0
            last_v = int(np.flatnonzero(v)[-1]) + 1  # dlarf: trailing zeros of v skipped
            block = a[i:i + last_v, i + 1:]
            last_c = block.shape[1]  # and trailing zero columns of the block
            while last_c and not np.any(block[:, last_c - 1]):
                last_c -= 1
            if last_c:
                c = block[:, :last_c]
                w = c.T @ v[:last_v]
                update = work[:last_v, :last_c]  # v (τw)ᵀ, in a buffer laid out like a (no allocation per step)
                np.multiply(v[:last_v, None], (tau * w)[None, :], out=update)
                c -= update
        j = i + 1 + np.flatnonzero(vn1[i + 1:] != 0.0)  # downdate the partial norms (LAWN 176)
        temp = np.maximum(1.0 - (np.abs(a[i, j]) / vn1[j]) ** 2, 0.0)
        temp2 = temp * (vn1[j] / vn2[j]) ** 2
        redo = temp2 <= _TOL3Z
        vn1[j[~redo]] *= np.sqrt(temp[~redo])
        for jj in j[redo]:
            vn1[jj] = _norm(a[i + 1:, jj]) if i < m - 1 else 0.0
            vn2[jj] = vn1[jj]
    return diag, perm
