"""The entropic (log-det) prior toward the nominal model, and the fit that minimises with it.

Each link's ten standard parameters are its 4 × 4 pseudo-inertia ``P = [[Σ, h], [hᵀ, m]]``
(:func:`sysid.model.physical.pseudo_inertia`), a density's second moments. The divergence of
Lee, Wensing & Park ("Geometric robot dynamic identification: a convex programming approach",
IEEE T-RO 36(2), 2020) between a link and its nominal ``P₀`` is the Bregman divergence of
``−log det``::

    D(P ‖ P₀) = −log det P + log det P₀ + tr(P₀⁻¹ P) − 4

(the KL divergence of two zero-mean Gaussians of covariances P₀ and P, times two). It is zero
at the nominal, positive elsewhere, invariant to the link frame and to the units of length
and mass (``P → T P Tᵀ`` for any invertible T, a rigid change of frame or a change of unit,
leaves it unchanged), and infinite on the boundary of the physical cone: a minimiser of
``½ φᵀAφ − bᵀφ + λ Σ_k D(P_k ‖ P₀_k)`` is physically consistent by construction, with no LMI
step. Its Hessian at the nominal weighs each direction by the link's own shape (a thin link
resists thinning more than a round one), where the Euclidean prior of :mod:`sysid.estimation.fit`
weighs every parameter by one scale per kind.

:func:`solve_entropic` minimises that objective, plus the Euclidean prior the caller keeps on
friction and armature (inside ``H`` and ``g``), under box bounds, by Newton's method with a
log barrier on the finite bounds (Boyd & Vandenberghe §11.3, as
:mod:`sysid.estimation.lmi_barrier`): the objective is smooth and strictly convex on the cone,
each damped Newton step's line search keeps every ``P_k`` positive definite, and the
barrier's certified gap ``m / t`` ends the path. A nominal link that is not consistent (a CAD
URDF: the Kinova Gen3's shoulder has ixx > iyy + izz) has no ``log det P₀``; it is replaced by
:func:`consistent_nominal` (its pseudo-inertia's eigenvalues raised to a floor) and the fit
says so.
"""

from __future__ import annotations

import math

import numpy as np

from sysid.errors import SolverError
from sysid.estimation.consistency import nearest_consistent
from sysid.model.physical import pseudo_inertia

__all__ = ["NOMINAL_FLOOR", "consistent_nominal", "divergence", "divergence_terms", "entropic_record",
           "entropic_solution", "n_links_of", "projection_warning", "solve_entropic"]

#: A nominal link whose pseudo-inertia has an eigenvalue below this fraction of its largest
#: second-moment eigenvalue (the three smallest of P: kg·m², against the mass in kg) is raised to
#: it. 0.05 of the largest moment keeps a projected link as thin as the thinnest consistent links of
#: the Kinova URDF (4e-4 against 1e-2 kg·m²); a smaller floor would make the prior hold the link
#: nearly flat (tr(P₀⁻¹P) weighs a direction by the inverse of P₀'s eigenvalue there).
NOMINAL_FLOOR: float = 0.05

_BASIS = np.stack([pseudo_inertia(np.eye(10)[i]) for i in range(10)])  # (10, 4, 4): P is linear in φ
#: Newton steps per centring and in all, at most; centred when the Newton decrement λ² is below
#: _CENTRED, or below _STALLED and no longer halving (the rounding floor of t·f at large t). A small
#: weight puts the answer far from the nominal, near the cone's boundary, where damped Newton's
#: method crawls (a small eigenvalue of P roughly doubling per step): 300–700 steps per centring on
#: the Kinova torque-sensor logs at relative weights of 1e-6, ~100 steps in all at 1e-2 and above.
_MAX_INNER, _MAX_TOTAL = 5000, 20000
_CENTRED, _STALLED = 1e-10, 1e-6
#: Per centring, the divergence's weight falls (until it is the caller's) and the bound barrier's
#: t grows by this factor; the loop stops at a certified gap m / t below GAP_RTOL × (1 + |f(start)|)
#: (f's scale: half the data's sum of squares), or, when Newton's method meets the rounding floor
#: of a large t first, at the last centred point whose gap is below _ACCEPTABLE_RTOL of it.
#: Newton steps for the six relative weights 1e-4 ... 10 on the Kinova torque-sensor sums at 12
#: and 20 Hz, by factor: 2: 949 and 997; 3: 890 and 991; 5: 878 and 1128; 10: 1186 and 1831 (the
#: smallest weight's path crawls more with larger factors: 620 and 1252 steps at 10, 277 and 385 at 3).
_MU, _MU_BOUNDS, GAP_RTOL, _ACCEPTABLE_RTOL = 3.0, 50.0, 1e-13, 1e-10
#: The path's first weight of the divergence, relative to the mean diagonal of the scaled data
#: Hessian: there the prior outweighs the data and the nominal is close to the answer.
_START_WEIGHT = 1e2


def n_links_of(names: tuple[str, ...]) -> int:
    """The number of links of a parameter vector: its leading ``link.m`` ... blocks of ten."""
    return sum(1 for n in names if n.rsplit(".", 1)[-1] == "m")


def _cholesky_logdet(p: np.ndarray) -> np.ndarray | None:
    """(L,) log det of each (4, 4) matrix, or None when one is not positive definite."""
    try:
        chol = np.linalg.cholesky(p)
    except np.linalg.LinAlgError:
        return None
    return 2.0 * np.sum(np.log(np.diagonal(chol, axis1=-2, axis2=-1)), axis=-1)


def consistent_nominal(nominal: np.ndarray, n_links: int, floor: float = NOMINAL_FLOOR) -> tuple[np.ndarray, list[int]]:
    """The nominal with every inconsistent link replaced by a strictly consistent one.

    A link whose pseudo-inertia's smallest eigenvalue is below ``floor`` × its largest
    second-moment eigenvalue gets its eigenvalues raised to that level (the Frobenius-nearest
    matrix above the floor, :func:`sysid.estimation.consistency.nearest_consistent`).

    Args:
        nominal: (p,) nominal parameters; the first 10·n_links are links.
        n_links: number of links.
        floor: relative eigenvalue floor.

    Returns:
        (p,) the consistent nominal, and the indices of the links changed.
    """
    out = np.array(nominal, dtype=float)
    changed = []
    for k in range(n_links):
        link = out[10 * k: 10 * k + 10]
        w = np.linalg.eigvalsh(pseudo_inertia(link))
        level = floor * max(float(w[2]), 0.0)
        if not w[0] > 1e-9 * abs(w[-1]):  # a consistent link, however thin, is kept as it is
            top = max(float(w[-1]), 1e-12)
            out[10 * k: 10 * k + 10] = nearest_consistent(link, rel_floor=max(level, 1e-12 * top) / top)
            changed.append(k)
    return out, changed


def divergence_terms(phi: np.ndarray, nominal: np.ndarray, n_links: int,
                     scale: np.ndarray | None = None) -> tuple[float, np.ndarray, np.ndarray]:
    """Σ_k D(P_k ‖ P₀_k), its gradient and its per-link Hessian blocks.

    Args:
        phi: (p,) parameters; the first 10·n_links are links (SI).
        nominal: (p,) the consistent nominal (links strictly positive definite).
        n_links: number of links.
        scale: (10·n_links,) derivatives taken with respect to ``φ / scale`` (None: φ itself).

    Returns:
        value (inf when a link is not positive definite), gradient (10·n_links,) and Hessian
        blocks (n_links, 10, 10).
    """
    n_in = 10 * n_links
    c = _BASIS[None] * (np.ones((n_links, 10)) if scale is None
                        else np.reshape(scale[:n_in], (n_links, 10)))[:, :, None, None]
    p = np.einsum("kj,jab->kab", np.reshape(phi[:n_in], (n_links, 10)), _BASIS)
    p0 = np.einsum("kj,jab->kab", np.reshape(nominal[:n_in], (n_links, 10)), _BASIS)
    logdet, logdet0 = _cholesky_logdet(p), _cholesky_logdet(p0)
    if logdet0 is None:
        raise SolverError("the entropic prior needs a consistent nominal; pass it through consistent_nominal")
    if logdet is None:
        return math.inf, np.full(n_in, np.nan), np.full((n_links, 10, 10), np.nan)
    p_inv, p0_inv = np.linalg.inv(p), np.linalg.inv(p0)
    value = float(np.sum(-logdet + logdet0 + np.einsum("kab,kba->k", p0_inv, p) - 4.0))
    m = np.matmul(p_inv[:, None], c)  # (L, 10, 4, 4): P⁻¹ C_j
    grad = np.einsum("kab,kjba->kj", p0_inv, c) - np.trace(m, axis1=2, axis2=3)
    hess = np.einsum("kiab,kjba->kij", m, m)
    return value, grad.ravel(), hess


def divergence(phi: np.ndarray, nominal: np.ndarray, n_links: int) -> float:
    """Σ_k D(P_k ‖ P₀_k) of the first 10·n_links parameters (inf outside the cone)."""
    return divergence_terms(phi, nominal, n_links)[0]


def _interior_start(start: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """``start`` (scaled) moved strictly inside the finite bounds."""
    width = np.where(np.isfinite(lo) & np.isfinite(hi), hi - lo, np.inf)
    pad = np.minimum(1e-2, 0.25 * width)
    return np.clip(start, np.where(np.isfinite(lo), lo + pad, -np.inf), np.where(np.isfinite(hi), hi - pad, np.inf))


def solve_entropic(H: np.ndarray, g: np.ndarray, lower: np.ndarray, upper: np.ndarray, n_links: int,
                   nominal: np.ndarray, weight: float, scale: np.ndarray) -> np.ndarray:
    """Minimise ``½ φᵀHφ + gᵀφ + weight · Σ_k D(P_k ‖ P₀_k)`` with ``lower ≤ φ ≤ upper``.

    A path from the nominal: the divergence's weight W starts at :data:`_START_WEIGHT` × the
    data's scale (where the nominal is nearly the answer) and falls by :data:`_MU` per centring
    to ``weight``, with the bounds' barrier at the same weight (t = 1/W: the links' −log det and
    the bounds' −log are one self-concordant barrier, and each centring starts from the last
    one's answer); then t alone rises until the bounds' gap ``m / t`` is below
    :data:`GAP_RTOL` of the objective's scale.

    Args:
        H: (p, p) symmetric positive semi-definite Hessian (data, regularisation and any
            Euclidean prior on the non-link parameters); g: (p,) linear term.
        lower, upper: (p,) bounds (±inf where there is none).
        n_links: the first 10·n_links entries of φ are links.
        nominal: (p,) consistent nominal (:func:`consistent_nominal`): the prior's centre and the start.
        weight: λ > 0 [the objective's unit, N²·m²].
        scale: (p,) positive variable scales.

    Returns:
        (p,) the minimiser; every link strictly inside the physical cone.

    Raises:
        SolverError: the nominal is outside the box, or Newton's method did not reach its gap.
    """
    if not weight > 0:
        raise SolverError(f"the entropic prior needs a weight > 0, got {weight!r}")
    n_in = 10 * n_links
    scale = np.asarray(scale, dtype=float)
    hs, gs = H * np.outer(scale, scale), g * scale
    lo, hi = lower / scale, upper / scale
    has_lo, has_hi = np.isfinite(lo), np.isfinite(hi)
    y = _interior_start(np.asarray(nominal, dtype=float) / scale, lo, hi)
    if np.any(has_lo & (y <= lo)) or np.any(has_hi & (y >= hi)) or not np.isfinite(
            divergence_terms(y * scale, nominal, n_links)[0]):
        raise SolverError("entropic prior: the nominal model lies outside the --bounds box (or its clipped links "
                          "are not physical); widen the bounds or use --prior-metric euclidean")
    m = int(has_lo.sum() + has_hi.sum())
    f0 = 0.5 * y @ hs @ y + gs @ y
    gap_tol = GAP_RTOL * (1.0 + abs(f0))
    w = max(weight, _START_WEIGHT * float(np.mean(np.diag(hs)[:n_in])) if n_in else weight)
    t = 1.0 / w  # first the links' log det and the bounds' barrier share one weight, both falling
    steps, last = 0, None
    while steps < _MAX_TOTAL:
        # the rounding floor of t·f: Newton's decrement cannot be resolved below ~1e-12 of it
        stall = max(_STALLED, 1e-12 * t * (1.0 + abs(f0)))
        found, used = _centre(y, t, w, lo, hi, has_lo, has_hi, scale, nominal, n_links, hs, gs,
                              min(_MAX_INNER, _MAX_TOTAL - steps), stall)
        steps += used
        if found is None:
            if last is not None and last[1] == weight and m / last[0] <= _ACCEPTABLE_RTOL * (1.0 + abs(f0)):
                return y * scale  # the rounding floor of a large t, past an acceptable gap
            break
        y = found
        if w == weight and (m == 0 or m / t <= gap_tol):
            return y * scale
        last = (t, w)
        if w > weight:
            w = max(weight, w / _MU)
            t = 1.0 / w
        else:  # then the bounds' barrier alone falls (t·w > 1: the divergence is part of the objective)
            t *= _MU_BOUNDS
    raise SolverError(f"entropic-prior fit: Newton's method did not converge in {steps} steps; "
                      "use --prior-metric euclidean or give a larger --prior")


def _centre(y, t, w, lo, hi, has_lo, has_hi, scale, nominal, n_links, hs, gs, budget, stall=_STALLED):
    """Damped Newton's method on ``t·(½yᵀHy + gᵀy + w·D) − Σ log(slacks)`` from y.

    Returns:
        (the centred point, or None when a step or the line search fails; the steps used).
    """
    previous = math.inf
    n_in = 10 * n_links
    p0_inv = np.linalg.inv(np.einsum("kj,jab->kab", np.reshape(nominal[:n_in], (n_links, 10)), _BASIS))
    for used in range(1, budget + 1):
        _, dg, dh = divergence_terms(y * scale, nominal, n_links, scale)
        grad = hs @ y + gs
        grad[:n_in] += w * dg
        hess = hs.copy()
        for k in range(n_links):
            hess[10 * k:10 * k + 10, 10 * k:10 * k + 10] += w * dh[k]
        grad, hess = t * grad, t * hess
        d_lo = np.where(has_lo, y - lo, np.inf)
        d_hi = np.where(has_hi, hi - y, np.inf)
        grad += -1.0 / d_lo + 1.0 / d_hi
        hess[np.diag_indices(len(y))] += 1.0 / d_lo**2 + 1.0 / d_hi**2
        d = 1.0 / np.sqrt(np.maximum(np.diag(hess), 1e-300))  # Jacobi equilibration of the solve
        try:
            step = -d * np.linalg.solve(hess * np.outer(d, d), d * grad)
        except np.linalg.LinAlgError:
            return None, used
        decrement = float(-grad @ step)
        if not np.isfinite(decrement):
            return None, used
        if decrement <= _CENTRED or (decrement <= stall and decrement > 0.5 * previous):
            return y, used
        previous = decrement
        alpha = _line_search(y, step, t, w, decrement, lo, hi, has_lo, has_hi, scale, n_links, hs, gs, p0_inv)
        if alpha is None:
            return (y if decrement <= stall else None), used
        y = y + alpha * step
    return None, budget


def _line_search(y, step, t, w, decrement, lo, hi, has_lo, has_hi, scale, n_links, hs, gs, p0_inv) -> float | None:
    """Backtracking (Armijo, 1/4 of the decrement) along ``step``, every link kept positive definite and
    every bound slack positive; the barrier's change is computed from differences (no cancellation
    of t·f at large t). None when no step of at least 1e-12 decreases it."""
    n_in = 10 * n_links
    slope, curve = float(step @ (hs @ y + gs)), float(step @ hs @ step)
    p_now = np.einsum("kj,jab->kab", np.reshape((y * scale)[:n_in], (n_links, 10)), _BASIS)
    p_step = np.einsum("kj,jab->kab", np.reshape((step * scale)[:n_in], (n_links, 10)), _BASIS)
    lin = float(np.einsum("kab,kba->", p0_inv, p_step))
    logdet_now = _cholesky_logdet(p_now)
    alpha = 1.0
    while alpha >= 1e-12:
        trial = y + alpha * step
        if not (np.any(has_lo & (trial <= lo)) or np.any(has_hi & (trial >= hi))):
            logdet = _cholesky_logdet(p_now + alpha * p_step)
            if logdet is not None:
                value = t * (alpha * slope + 0.5 * alpha**2 * curve
                             + w * (alpha * lin - float(np.sum(logdet - logdet_now))))
                value -= float(np.sum(np.log1p(alpha * step[has_lo] / (y[has_lo] - lo[has_lo]))))
                value -= float(np.sum(np.log1p(-alpha * step[has_hi] / (hi[has_hi] - y[has_hi]))))
                if value <= -0.25 * alpha * decrement:
                    return alpha
        alpha *= 0.5
    return None


def entropic_solution(problem, nominal: np.ndarray, n_links: int, weight: float):
    """:func:`solve_entropic` of a fit's QP (its H and g: data, regularisation, Euclidean prior on
    friction and armature) as a verified :class:`sysid.estimation.qp.QPSolution`.

    The nominal is made consistent first (:func:`consistent_nominal`). The KKT residual is that of
    the whole objective (divergence included), with each bound's multiplier recomputed from the
    gradient where the answer is within 1e-9 of its scale of the bound.

    Raises:
        SolverError: Newton's method failed, or a link of the answer is not positive definite.
    """
    from sysid.estimation.qp import QPSolution

    centre, _ = consistent_nominal(nominal, n_links)
    x = solve_entropic(problem.H, problem.g, problem.lower, problem.upper, n_links, centre, weight, problem.scale)
    value, dgrad, _ = divergence_terms(x, centre, n_links, problem.scale)
    if not math.isfinite(value):
        raise SolverError("entropic-prior fit left the physical cone (a link is not positive definite); "
                          "use --prior-metric euclidean")
    s = problem.scale
    grad = (problem.H @ x + problem.g) * s
    grad[:10 * n_links] += weight * dgrad
    at_lo = np.isfinite(problem.lower) & (x - problem.lower <= 1e-9 * s)
    at_hi = np.isfinite(problem.upper) & (problem.upper - x <= 1e-9 * s)
    lam = np.where(at_lo, np.minimum(-grad, 0.0), 0.0) + np.where(at_hi, np.maximum(-grad, 0.0), 0.0)
    kkt = float(np.max(np.abs(grad + lam), initial=0.0) / max(1.0, float(np.max(np.abs(problem.g * s), initial=0.0))))
    objective = float(0.5 * x @ problem.H @ x + problem.g @ x + weight * value)
    return QPSolution(x, lam / s, "entropic-newton", "certified barrier gap", kkt, 0.0, objective)


def entropic_record(phi: np.ndarray, nominal: np.ndarray, n_links: int) -> dict:
    """The entropic prior's part of params.json: each link's divergence from its (consistent) nominal."""
    centre, projected = consistent_nominal(nominal, n_links)
    per_link = [divergence(phi[10 * k:10 * k + 10], centre[10 * k:10 * k + 10], 1) for k in range(n_links)]
    return {"divergence": float(sum(per_link)), "divergence_per_link": per_link,
            "nominal_projected_links": projected,
            "meaning_entropic": "links: lambda x (-log det P + log det P0 + tr(P0^-1 P) - 4) per link, P its "
                                "pseudo-inertia, P0 the nominal's (inconsistent nominal links projected); friction "
                                "and armature: the Euclidean prior (move_sigma)"}


def projection_warning(bad_links) -> str:
    """The fit's warning when the entropic prior's centre had to be projected (``bad_links``:
    :class:`sysid.model.physical.LinkConsistency` of the inconsistent nominal links)."""
    return ("prior-inconsistent: nominal inertias of " + ", ".join(
        f"{c.link} (pseudo-inertia eigenvalue {c.min_eigenvalue:.3g})" for c in bad_links)
        + f" are not physically consistent; the entropic prior is centred on their nearest consistent "
          f"pseudo-inertia (eigenvalues raised to {NOMINAL_FLOOR:g} of the largest second moment; fix the URDF "
          "to trust it as a prior)")
