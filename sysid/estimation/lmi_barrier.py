"""The consistent (LMI) fit by a log-barrier interior-point method, in numpy.

The problem of :func:`sysid.estimation.consistency.solve_lmi` is convex: a quadratic objective,
one linear matrix inequality per link (its pseudo-inertia, linear in the ten parameters, at
least ``J_min``) and box bounds. It is small (a 4 × 4 cone per link, tens of variables), so
Newton's method on the barrier problem (Boyd & Vandenberghe, *Convex Optimization*, §11.3)
solves it in a few tens of 84 × 84 linear solves:

    minimise  t·f(y) − Σ_k log det S_k(y) − Σ_i log(y_i − l_i) − Σ_i log(u_i − y_i)

for increasing t, with ``y = φ / scale``, ``S_k = J(φ_k) − J_min,k`` and the finite bounds only.
Each centring step is a damped Newton step with a backtracking line search that keeps every
``S_k`` positive definite and every bound slack positive; a centring that fails (the Hessian's
condition grows with t) is retried from the last centred point with a smaller increase of t.
On the central path the duality gap is exactly ``m / t`` (m: 4 per link plus one per finite
bound; the barrier's dual point ``Z_k = S_k⁻¹ / t`` certifies it), so the loop stops at a gap
it can vouch for, not at an iteration count.

CasADi's ipopt on the log-Cholesky form (the reference, kept as the fallback) spent 0.12 s of
a 1.1 s whole job on the Panda bench building and running its solver; this takes ~20 ms. On the
180 LMI problems of the Kinova cross-validation table (``python -m tests.kinova_lmi``) its
minimum is never above ipopt's by more than 3e-13 |f|, it is below in 12 (ipopt stopped short,
by up to 3e-4 |f|, reporting success), and it converged where ipopt failed twice. When it
cannot start (a start point outside the box, a Hessian that is not positive definite) or
reaches no acceptable gap, it returns None and the caller runs ipopt.
"""

from __future__ import annotations

import numpy as np

from sysid.model.physical import pseudo_inertia

__all__ = ["BARRIER_ACCEPTABLE_RTOL", "BARRIER_GAP_RTOL", "solve_lmi_barrier"]

#: The barrier loop stops when the certified gap m/t is below this fraction of ``1 + |f(start)|``
#: (f's scale: half the data's sum of squares). 1e-14 of it moves the training RMSE by ~1e-11
#: relative; ipopt's own tolerance (1e-12 on its scaled error) is of the same order.
BARRIER_GAP_RTOL: float = 1e-14
#: When the Hessian is so ill-conditioned that centring fails before that gap (a condition
#: number of 2.5e13 on the Kinova current logs: Newton stalls at t ~ 1e11), the last centred
#: point is returned if its certified gap is below this fraction (as ipopt's acceptable level).
BARRIER_ACCEPTABLE_RTOL: float = 1e-12
#: The barrier weight grows by this factor per centring (a failed centring retries with its
#: square root). Measured on the Panda bench and the 180 Kinova LMI problems: 100 takes 19 ms
#: and 37–52 ms (median), 20 takes 33 and 49 ms; the same minimisers to 1e-14 |f|.
_MU: float = 100.0
#: Newton steps per centring and in all, at most (a run needs 30–80 in all); per centring once
#: an acceptable point is in hand.
_MAX_INNER, _MAX_TOTAL, _MAX_INNER_ACCEPTABLE = 60, 400, 12
#: Centred when the Newton decrement λ² is below this (the barrier is then within λ²/2 of its
#: minimum along the path, a fraction of the gap m/t it certifies). Below _STALLED, a step that
#: no longer halves λ² or whose line search finds no decrease is at the rounding floor of t·f
#: (an ill-conditioned Hessian at large t: met on the Kinova logs) and counts as centred too.
_CENTRED, _STALLED = 1e-9, 1e-5

_BASIS = np.stack([pseudo_inertia(np.eye(10)[i]) for i in range(10)])  # (10, 4, 4): J is linear in φ


def _link_terms(s: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Gradient (L, 10) and Hessian (L, 10, 10) of −Σ log det S_k in each link's own variables."""
    s_inv = np.linalg.inv(s)
    m = np.matmul(s_inv[:, None], c)  # (L, 10, 4, 4): S⁻¹ C_i
    grad = -np.trace(m, axis1=2, axis2=3)
    hess = np.einsum("kiab,kjba->kij", m, m)
    return grad, hess


def _logdet(s: np.ndarray) -> np.ndarray | None:
    """(L,) log det of each (4, 4) matrix of s, or None when one is not positive definite.

    By Cholesky: a positive determinant alone does not make a matrix definite (two negative
    eigenvalues), and a long step can land there.
    """
    try:
        chol = np.linalg.cholesky(s)
    except np.linalg.LinAlgError:
        return None
    return 2.0 * np.sum(np.log(np.diagonal(chol, axis1=1, axis2=2)), axis=1)


def solve_lmi_barrier(H: np.ndarray, g: np.ndarray, lower: np.ndarray, upper: np.ndarray, n_links: int,
                      start: np.ndarray, margins: list[np.ndarray], scale: np.ndarray) -> np.ndarray | None:
    """Minimise ``½ φᵀHφ + gᵀφ`` with ``J(φ_k) ⪰ J(margin_k)`` per link and ``lower ≤ φ ≤ upper``.

    Args:
        H: (p, p) positive definite Hessian; g: (p,) linear term; lower, upper: (p,) bounds
            (±inf where there is none).
        n_links: the first 10·n_links entries of φ are links.
        start: (p,) start whose links are strictly inside their cones (``J(φ_k − margin_k) ≻ 0``).
        margins: n_links (10,) parameters of each link's ``J_min``.
        scale: (p,) positive variable scales.

    Returns:
        (p,) the minimiser (certified gap below BARRIER_GAP_RTOL, or BARRIER_ACCEPTABLE_RTOL when
        centring stalls first), or None when the method cannot start or reaches neither.
    """
    p, n_in = len(g), 10 * n_links
    scale = np.asarray(scale, dtype=float)
    hs = H * np.outer(scale, scale)
    gs = g * scale
    lo, hi = lower / scale, upper / scale
    has_lo, has_hi = np.isfinite(lo), np.isfinite(hi)
    y = np.asarray(start, dtype=float) / scale
    # free variables (friction, armature) start strictly inside their bounds
    rest = np.arange(n_in, p)
    width = np.where(has_lo[rest] & has_hi[rest], hi[rest] - lo[rest], np.inf)
    pad = np.minimum(1e-2, 0.25 * width)
    y[rest] = np.clip(y[rest], np.where(has_lo[rest], lo[rest] + pad, -np.inf),
                      np.where(has_hi[rest], hi[rest] - pad, np.inf))
    if np.any(has_lo & (y <= lo)) or np.any(has_hi & (y >= hi)):
        return None  # a link's start outside its box: ipopt's business
    c = (_BASIS[None] * scale[:n_in].reshape(n_links, 10)[:, :, None, None])  # (L, 10, 4, 4): ∂S_k/∂y_k,i
    j_min = np.einsum("ki,iab->kab", np.reshape(margins, (n_links, 10)), _BASIS) if n_links else np.zeros((0, 4, 4))

    def cones(y: np.ndarray) -> np.ndarray:
        return np.einsum("ki,kiab->kab", y[:n_in].reshape(n_links, 10), c) - j_min

    if n_links and _logdet(cones(y)) is None:
        return None
    try:
        np.linalg.cholesky(hs)
    except np.linalg.LinAlgError:
        return None
    m = 4 * n_links + int(has_lo.sum() + has_hi.sum())
    f0 = 0.5 * y @ hs @ y + gs @ y
    f_min = -0.5 * gs @ np.linalg.solve(hs, gs)  # the unconstrained minimum: the gap at the start is below f0 - f_min
    gap_tol = BARRIER_GAP_RTOL * (1.0 + abs(f0))
    t = m / max(f0 - f_min, gap_tol)

    def change(y: np.ndarray, step: np.ndarray, t: float, slope: float, curve: float, alpha: float,
               logdet_now: np.ndarray | None) -> float | None:
        """The barrier at y + α·step minus at y, from differences (no cancellation of t·f at large t)."""
        trial = y + alpha * step
        if np.any(has_lo & (trial <= lo)) or np.any(has_hi & (trial >= hi)):
            return None
        value = t * (alpha * slope + 0.5 * alpha**2 * curve)
        if n_links:
            logdet = _logdet(cones(trial))
            if logdet is None:
                return None
            value -= float(np.sum(logdet - logdet_now))
        value -= float(np.sum(np.log1p(alpha * step[has_lo] / (y[has_lo] - lo[has_lo]))))
        value -= float(np.sum(np.log1p(-alpha * step[has_hi] / (hi[has_hi] - y[has_hi]))))
        return value

    def centre(y: np.ndarray, t: float, budget: int) -> tuple[np.ndarray | None, int]:
        """Newton's method on the barrier at weight t from y: (the centred point or None, steps used)."""
        previous = np.inf
        for used in range(1, budget + 1):
            grad = t * (hs @ y + gs)
            hess = t * hs
            d_lo = np.where(has_lo, y - lo, np.inf)
            d_hi = np.where(has_hi, hi - y, np.inf)
            grad += -1.0 / d_lo + 1.0 / d_hi
            hess[np.diag_indices(p)] += 1.0 / d_lo**2 + 1.0 / d_hi**2
            if n_links:
                lg, lh = _link_terms(cones(y), c)
                grad[:n_in] += lg.ravel()
                for k in range(n_links):
                    hess[10 * k:10 * k + 10, 10 * k:10 * k + 10] += lh[k]
            d = 1.0 / np.sqrt(np.diag(hess))  # Jacobi equilibration of the solve
            try:
                step = -d * np.linalg.solve(hess * np.outer(d, d), d * grad)
            except np.linalg.LinAlgError:
                return None, used
            decrement = float(-grad @ step)  # λ², the Newton decrement squared
            if not np.isfinite(decrement):
                return None, used
            if decrement <= _CENTRED or (decrement <= _STALLED and decrement > 0.5 * previous):
                return y, used  # centred, or at the rounding floor of this t (Newton no longer halves λ²)
            previous = decrement
            slope, curve = float(step @ (hs @ y + gs)), float(step @ hs @ step)
            logdet_now = _logdet(cones(y)) if n_links else None
            alpha = 1.0
            while alpha >= 1e-10:
                value = change(y, step, t, slope, curve, alpha, logdet_now)
                if value is not None and value <= -0.25 * alpha * decrement:
                    break
                alpha *= 0.5
            if alpha < 1e-10:  # no decrease left to find: centred to rounding, or stuck
                return (y if decrement <= _STALLED else None), used
            y = y + alpha * step
        return None, budget

    # Path following: centre, certify, raise t. A centring that fails (the Newton direction is
    # no longer accurate enough: the Hessian's condition grows with t) is retried from the last
    # centred point with a smaller growth factor; once a point's gap is acceptable, a failure
    # ends the run with it, after a short budget (the rounding floor is not worth 60 steps).
    steps, factor = 0, _MU
    acceptable = BARRIER_ACCEPTABLE_RTOL * (1.0 + abs(f0))
    good: np.ndarray | None = None  # the last centred point whose gap is acceptable
    last: tuple[np.ndarray, float] | None = None  # the last centred point and its t
    while steps < _MAX_TOTAL:
        budget = min(_MAX_INNER if good is None else _MAX_INNER_ACCEPTABLE, _MAX_TOTAL - steps)
        found, used = centre(y, t, budget)
        steps += used
        if found is not None:
            y = found
            if m / t <= gap_tol:
                return y * scale
            if m / t <= acceptable:
                good = y.copy()
            last = (y.copy(), t)
            t *= factor
            continue
        if good is not None:
            return good * scale
        if last is None or factor < 2.0:
            return None
        factor = float(np.sqrt(factor))
        y, t = last[0].copy(), last[1] * factor
    return None if good is None else good * scale
