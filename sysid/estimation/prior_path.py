"""One box-constrained QP for several weights of a diagonal prior, from one eigen-decomposition.

Cross-validation solves each fold's QP for every candidate prior weight w
(:func:`sysid.estimation.fit.qp_estimates`)::

    min_x  ½ xᵀ (H₀ + w·D) x + (g₀ + w·d_g)ᵀ x     s.t.  lower ≤ x ≤ upper,   D diagonal

A fit's box bounds few variables (friction and armature >= 0: 14 of 84 for a 7-joint arm).
:func:`sysid.estimation.qp.solve_inside_bounds` eliminates the unbounded ones u per weight (one
Cholesky of H_uu(w) and its solves); here H_uu(w) = P (M + w·𝟙) P with P = D_uu^½ and
M = P⁻¹ H₀,uu P⁻¹ = Q Λ Qᵀ, so with W = P⁻¹ Q::

    H_uu(w)⁻¹ = W (Λ + w)⁻¹ Wᵀ

and every weight's reduced problem on the bounded variables b is a few products with
C = Wᵀ H₀,ub (the off-diagonal block does not depend on w, D being diagonal):
``H_red(w) = H_bb(w) − Cᵀ (Λ + w)⁻¹ C``, ``g_red(w) = g_b(w) − Cᵀ (Λ + w)⁻¹ (c₀ + w·c₁)``.
The box QP on b is the same active set as before (:func:`sysid.estimation.box_qp.box_minimiser`),
the same minimiser to rounding (a test compares them weight by weight).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from sysid.estimation.box_qp import box_minimiser
from sysid.estimation.qp import UNBOUNDED_FACTOR

__all__ = ["solve_prior_path"]


def solve_prior_path(h0: np.ndarray, g0: np.ndarray, d: np.ndarray, dg: np.ndarray, lower: np.ndarray,
                     upper: np.ndarray, scale: np.ndarray, weights: Sequence[float],
                     active: dict[int, np.ndarray] | None = None) -> list[np.ndarray | None] | None:
    """The minimiser for each weight w of ``weights`` (module docstring), in the caller's units.

    Args:
        h0: (p, p) symmetric Hessian without the prior; g0: (p,) its linear term.
        d: (p,) the prior's diagonal per unit weight (>= 0); dg: (p,) its linear term per unit weight.
        lower, upper: (p,) bounds (±inf where none); scale: (p,) positive variable scales.
        weights: prior weights (>= 0).
        active: weight index -> active set (-1, 0, +1 per bounded variable) of a neighbouring
            problem (the previous cross-validation fold's), tried first with the previous
            weight's, and replaced by this problem's; None: the previous weight's only.

    Returns:
        (p,) per weight, None for a weight whose reduced problem failed (not definite, an
        unbounded answer: the caller solves that one alone); or None for all when the path does
        not apply (no bounded or no unbounded variable, an unbounded variable without a prior,
        H₀,uu not definite where a weight is 0).
    """
    s = np.asarray(scale, dtype=float)
    h = h0 * np.outer(s, s)
    h = 0.5 * (h + h.T)
    g0s, dgs, ds = g0 * s, dg * s, d * s * s
    lo, hi = lower / s, upper / s
    bounded = np.isfinite(lo) | np.isfinite(hi)
    u, b = np.flatnonzero(~bounded), np.flatnonzero(bounded)
    if not len(u) or not len(b) or np.any(ds[u] <= 0):
        return None
    pu = np.sqrt(ds[u])
    lam, q = np.linalg.eigh(h[np.ix_(u, u)] / np.outer(pu, pu))
    if lam[0] <= 1e-13 * abs(lam[-1]) and min(weights) <= 0:
        return None  # H₀,uu not safely definite: the weight 0 is left to the Cholesky path
    w_mat = q / pu[:, None]  # W = P⁻¹ Q
    c = w_mat.T @ h[np.ix_(u, b)]
    c0, c1 = w_mat.T @ g0s[u], w_mat.T @ dgs[u]
    h_bb, c_t = h[np.ix_(b, b)], c.T
    ds_b, g0s_b, dgs_b, lo_b, hi_b = ds[b], g0s[b], dgs[b], lo[b], hi[b]  # the weights' loop indexes none
    diagonal = np.diag_indices(len(b))
    out: list[np.ndarray | None] = []
    guess = None
    for k, w in enumerate(weights):
        inv = 1.0 / (lam + w)
        if not np.isfinite(inv).all() or (inv <= 0).any():
            out.append(None)
            continue
        h_red = h_bb - c_t @ (inv[:, None] * c)
        h_red[diagonal] += w * ds_b
        h_red = 0.5 * (h_red + h_red.T)
        rhs = c0 + w * c1
        g_red = g0s_b + w * dgs_b - c_t @ (inv * rhs)
        hint = active.get(k) if active is not None else None
        hint = hint if hint is not None and hint.shape == (len(b),) else None
        y_b = box_minimiser(h_red, g_red, lo_b, hi_b, 4 * len(b) + 10, (hint, guess))
        if y_b is None:
            out.append(None)
            guess = None
            continue
        y = np.empty(len(s))
        y[b] = y_b
        y[u] = -(w_mat @ (inv * (rhs + c @ y_b)))
        if not np.isfinite(y).all() or np.abs(y).max(initial=0.0) > UNBOUNDED_FACTOR:
            out.append(None)
            guess = None
            continue
        out.append(y * s)
        tol = 1e-12 * np.maximum(1.0, np.abs(y_b))
        guess = np.where(y_b <= lo_b + tol, -1, np.where(y_b >= hi_b - tol, 1, 0)).astype(np.int8)
        if active is not None:
            active[k] = guess
    return out
