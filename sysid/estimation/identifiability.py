"""The identifiability check: what the training data decide, and what the prior decides, before the solve.

It is linear algebra on the accumulated normal equations A = Σ YᵀY (unit joint weights: the
check comes before any WLS pass) and the prior the fit adds, ``P = diag(λ/σ_i²)``
(:func:`sysid.estimation.fit.prior_matrix` at the fit's weight). The fit minimises
``½‖Yφ − τ‖² + ½ (φ − φ0)ᵀ P (φ − φ0)``: read as a Gaussian posterior, A is the data's
information and P the prior's, in the same (the fit's) units.

**Informed share** of base parameter k (β = Eφ, :mod:`sysid.regressor.base`): the prior on φ
gives β the prior covariance C0 = E P⁻¹ Eᵀ, the data the information A_b (A on the base
columns), so ``share_k = 1 − var_post(β_k) / var_prior(β_k)`` with var_post from
(A_b + C0⁻¹)⁻¹: in [0, 1], free of units, and along a single direction the data's share of the
information μ/(1 + μ), μ = data information / prior information. It is also the shrinkage of
the fit: 1, the estimate follows the data; 0, it stays at nominal. Above :data:`INFORMED_SHARE`:
informed. A base parameter that involves a standard parameter without a prior (friction with
no nominal in the motors file) has a flat prior: the data alone set it (``informed_share:
null``), and its information is eliminated from the others' by the Schur complement, as a free
parameter's would be. (Computed in prior-scaled base coordinates z_k = β_k/√C0_kk, prior
correlation R = LLᵀ: LᵀÃL = U diag(μ) Uᵀ, V = LU, share_k = 1 − Σ_i V_ki²/(1 + μ_i).)

**Prior-decided directions**: in prior-whitened standard coordinates y = √P φ (the prior is
the identity there), the data information D⁻¹AD⁻¹ (D = √P) restricted to the identifiable
subspace (the range of (ED⁻¹)ᵀ: the p − r structurally unidentifiable directions are the
regularisation's, not counted here) has eigenvalues μ_i, the same as the base coordinates'
generalised ones, and orthonormal eigenvectors y_i, each a one-σ prior move of the standard
parameters. μ_i < :data:`PRIOR_DECIDES` (the data inform it less than the prior does): the
prior decides it; it is named by the standard parameters holding the largest shares of
‖y_i‖² = 1 (at least :data:`_DOMINANT`, at most four).

With no prior (weight 0) the shares are measured against :data:`REFERENCE_PRIOR`, the smallest
weight ``--prior auto`` tries, and the check says so: it then tells what the data leave to the
regularisation rather than to a prior.

**Friction separability** per joint: its friction columns' collinearity, the largest R² of
one column regressed on the joint's other friction columns (uncentred, as the regressor has
no intercept: from their Gram scaled to unit diagonal; 1: collinear). Slow motion makes
Coulomb's tanh(q̇/ε) a multiple of q̇; one-way motion makes it a constant, equal to the offset
and indistinguishable from a constant torque (:func:`sysid.estimation.diagnostics.one_way_joints`). A joint is not separable when
it moves one way only or its R² exceeds :data:`COLLINEAR_R2`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sysid.errors import InputError
from sysid.estimation.bounds import prior_sigma
from sysid.estimation.fit import prior_matrix
from sysid.regressor.base import BaseParameters
from sysid.regressor.friction import TERM_BY_NAME
from sysid.regressor.normal_equations import NormalEquations
from sysid.regressor.regressor import Regressor

__all__ = ["COLLINEAR_R2", "INFORMED_SHARE", "PRIOR_DECIDES", "REFERENCE_PRIOR", "FrictionSeparability",
           "Identifiability", "PriorDirection", "identifiability", "text_lines"]

#: A base parameter whose informed share exceeds this is informed by the data.
INFORMED_SHARE: float = 0.9
#: A direction whose data information is below this multiple of the prior's is decided by the prior.
PRIOR_DECIDES: float = 1.0
#: R² of a friction column on the joint's other friction columns above which they are not separable
#: (variance inflation 1/(1 − R²) above 50: the pair's estimates swap error freely). Two-way motion
#: keeps viscous against Coulomb well below: 0.56-0.63 on ever6's optimized excitation, at most 0.81
#: for a pure sine (E|q̇|/√E[q̇²] = 0.9); constant-speed or slow motion reaches 0.9998-1.
COLLINEAR_R2: float = 0.98
#: The prior weight the shares are measured against when the fit has no prior (the smallest
#: non-zero weight of :data:`sysid.estimation.select.PRIOR_CANDIDATES`).
REFERENCE_PRIOR: float = 1e-4
#: Dominant parameters of a direction: those holding at least this share of it, at most :data:`_MOST`.
_DOMINANT: float = 0.1
_MOST: int = 4


@dataclass(frozen=True)
class PriorDirection:
    """A direction of the identifiable parameters that the prior decides.

    Attributes:
        data_to_prior: μ, the data's information along it over the prior's (< 1).
        dominant: (standard parameter name, share of the direction) of its largest components in
            prior-whitened coordinates, shares in (0, 1] summing to at most 1.
    """

    data_to_prior: float
    dominant: tuple[tuple[str, float], ...]

    def __post_init__(self) -> None:
        if not (0.0 <= self.data_to_prior < np.inf):
            raise InputError(f"data_to_prior must be finite and >= 0, got {self.data_to_prior!r}")

    def to_dict(self) -> dict:
        """JSON form."""
        return {"data_to_prior": self.data_to_prior, "informed_share": self.data_to_prior / (1 + self.data_to_prior),
                "dominant": [{"name": n, "share": s} for n, s in self.dominant]}


@dataclass(frozen=True)
class FrictionSeparability:
    """Whether the data separate one joint's friction terms.

    Attributes:
        joint: the joint.
        terms: its friction terms (armature excluded: it acts through the mass matrix).
        one_way: the joint moves in one direction only in the training data.
        still: the joint does not move at all (:data:`sysid.estimation.diagnostics.STILL_RANGE`).
        collinearity: the largest R² of one friction column on the others (0: orthogonal, 1:
            collinear; 0 with a single term).
        pair: the most collinear column and the one it leans on most, or () with a single term.
    """

    joint: str
    terms: tuple[str, ...]
    one_way: bool
    collinearity: float
    pair: tuple[str, ...] = ()
    still: bool = False

    def __post_init__(self) -> None:
        if not (0.0 <= self.collinearity <= 1.0):
            raise InputError(f"collinearity of {self.joint} must be in [0, 1], got {self.collinearity!r}")

    @property
    def separable(self) -> bool:
        """Moving, both ways, and not collinear above :data:`COLLINEAR_R2`."""
        return not (self.still or self.one_way) and self.collinearity <= COLLINEAR_R2

    def reason(self) -> str:
        """Why not separable ("" when separable)."""
        if self.still:
            return "does not move: no friction term is seen"
        out = []
        if self.one_way:
            out.append("moves one way only: Coulomb friction is a constant torque there")
        if self.collinearity > COLLINEAR_R2:
            out.append(f"{' and '.join(self.pair)} columns collinear (R² {self.collinearity:.4f}; slow or one-way "
                       "motion)")
        return "; ".join(out)

    def to_dict(self) -> dict:
        """JSON form."""
        return {"joint": self.joint, "terms": list(self.terms), "still": self.still, "one_way": self.one_way,
                "collinearity_r2": self.collinearity, "collinear_pair": list(self.pair),
                "separable": self.separable, "reason": self.reason()}


@dataclass(frozen=True)
class Identifiability:
    """The check's result (see the module docstring for every definition).

    Attributes:
        names: (r,) base parameter names.
        informed_share: (r,) share of each base parameter's prior variance the data remove, in
            [0, 1]; NaN where the base parameter has no prior (the data alone set it).
        prior_weight: the prior weight measured against (relative, as ``--prior``).
        reference: True when the fit has no prior and :data:`REFERENCE_PRIOR` stood in.
        directions: the prior-decided directions, least informed first.
        friction: one entry per identified joint.
    """

    names: tuple[str, ...]
    informed_share: np.ndarray
    prior_weight: float
    reference: bool
    directions: tuple[PriorDirection, ...]
    friction: tuple[FrictionSeparability, ...]

    def __post_init__(self) -> None:
        if np.shape(self.informed_share) != (len(self.names),):
            raise InputError(f"informed_share must have shape ({len(self.names)},), got "
                             f"{np.shape(self.informed_share)}")

    @property
    def informed(self) -> tuple[str, ...]:
        """Base parameters with a prior whose informed share exceeds :data:`INFORMED_SHARE`."""
        return tuple(n for n, s in zip(self.names, self.informed_share) if np.isfinite(s) and s > INFORMED_SHARE)

    @property
    def no_prior(self) -> tuple[str, ...]:
        """Base parameters without a prior."""
        return tuple(n for n, s in zip(self.names, self.informed_share) if not np.isfinite(s))

    def to_dict(self) -> dict:
        """The ``fit.identifiability`` block of params.json and ``sysid fit --check-only --json``."""
        with_prior = len(self.names) - len(self.no_prior)
        return {
            "prior_weight": self.prior_weight, "reference_prior": self.reference,
            "informed_threshold": INFORMED_SHARE, "prior_decides_below": PRIOR_DECIDES,
            "collinear_r2_above": COLLINEAR_R2,
            "n_base": len(self.names), "n_with_prior": with_prior, "n_informed": len(self.informed),
            "informed_share": {n: (float(s) if np.isfinite(s) else None)
                               for n, s in zip(self.names, self.informed_share)},
            "no_prior": list(self.no_prior),
            "prior_decided": [d.to_dict() for d in self.directions],
            "friction": [f.to_dict() for f in self.friction],
            "friction_not_separable": [f.joint for f in self.friction if not f.separable],
            "meaning": "informed_share: 1 - posterior/prior variance of each base parameter under the fit's "
                       "prior (null: no prior, the data alone set it); prior_decided: eigen-directions whose "
                       "data information is below the prior's, named by their dominant base parameters; "
                       "friction: R² of a joint's friction columns on each other, and one-way motion",
        }


def text_lines(block: dict, most: int = 6) -> list[str]:
    """The human form of a check's JSON block (:meth:`Identifiability.to_dict`, as params.json holds it):
    a few lines, the worst first."""
    weight = (f"no prior: against a reference prior of weight {block['prior_weight']:g}" if block["reference_prior"]
              else f"prior weight {block['prior_weight']:g}")
    lines = [f"identifiability ({weight}): {block['n_informed']} of {block['n_with_prior']} base parameters with a "
             f"prior informed by the data (> {100 * block['informed_threshold']:g} % of their prior variance "
             f"removed); {len(block['no_prior'])} without a prior (the data alone set them)"]
    weak = sorted((s, n) for n, s in block["informed_share"].items()
                  if s is not None and s <= block["informed_threshold"])
    if weak:
        lines.append("  least informed: " + ", ".join(f"{n} {s:.2f}" for s, n in weak[:most])
                     + (f" and {len(weak) - most} more" if len(weak) > most else ""))
    decided = block["prior_decided"]
    lines.append(f"  directions the prior decides (data information below the prior's): {len(decided)}")
    for d in decided[:most]:
        lines.append(f"    data/prior {d['data_to_prior']:.3g}: "
                     + ", ".join(f"{c['name']} ({c['share']:.2f})" for c in d["dominant"]))
    if len(decided) > most:
        lines.append(f"    ... {len(decided) - most} more")
    by_reason: dict[str, list[str]] = {}
    for f in block["friction"]:
        if not f["separable"]:
            by_reason.setdefault(f["reason"], []).append(f["joint"])
    lines.append("  friction the data cannot separate: " + ("none" if not by_reason else
                 "; ".join(f"{', '.join(joints)} ({reason})" for reason, joints in by_reason.items())))
    return lines


def _flat_rows(base: BaseParameters, has_prior: np.ndarray) -> np.ndarray:
    """(r,) True where a base parameter involves a standard parameter without a prior."""
    return np.any((np.abs(base.E) > 0) & ~has_prior[None, :], axis=1)


def _scaled_pinv(m: np.ndarray) -> np.ndarray:
    """Pseudo-inverse of a symmetric PSD matrix after scaling it to unit diagonal (zero rows stay zero)."""
    d = np.sqrt(np.maximum(np.diag(m), 0.0))
    s = np.where(d > 0, 1.0 / np.where(d > 0, d, 1.0), 0.0)
    return np.linalg.pinv(m * np.outer(s, s), rcond=1e-12, hermitian=True) * np.outer(s, s)


def _shares(a_base: np.ndarray, c0: np.ndarray, flat: np.ndarray) -> np.ndarray:
    """Informed share of each base parameter with a prior (see the module docstring)."""
    q, f = np.flatnonzero(~flat), np.flatnonzero(flat)
    a_qq = a_base[np.ix_(q, q)]
    if len(f):  # the flat-prior parameters are free: their information is eliminated (Schur complement)
        a_qf = a_base[np.ix_(q, f)]
        a_qq = a_qq - a_qf @ _scaled_pinv(a_base[np.ix_(f, f)]) @ a_qf.T
    c = c0[np.ix_(q, q)]
    d = np.sqrt(np.diag(c))
    lower = np.linalg.cholesky(c / np.outer(d, d) + 1e-14 * np.eye(len(q)))  # prior correlation R = LLᵀ
    mu, u = np.linalg.eigh(lower.T @ (a_qq * np.outer(d, d)) @ lower)
    v = lower @ u
    return 1.0 - (v**2) @ (1.0 / (1.0 + np.maximum(mu, 0.0)))  # round-off below zero on an uninformed direction


def _r2(corr: np.ndarray, k: int) -> float:
    """R² of column k regressed on the others, from their correlation matrix (exact collinearity gives 1)."""
    others = [i for i in range(len(corr)) if i != k]
    c = corr[k, others]
    return float(np.clip(c @ np.linalg.pinv(corr[np.ix_(others, others)], rcond=1e-12, hermitian=True) @ c, 0.0, 1.0))


def _friction(regressor: Regressor, a: np.ndarray, one_way: set[str],
              still: set[str]) -> tuple[FrictionSeparability, ...]:
    out = []
    names = regressor.names
    for joint, terms in zip(regressor.robot.joints, regressor.friction.terms):
        kept = tuple(t for t in terms if not TERM_BY_NAME[t].in_mass_matrix)
        idx = [names.index(f"{joint}.{t}") for t in kept]
        r2, pair = 0.0, ()
        if len(idx) >= 2:
            g = a[np.ix_(idx, idx)]
            d = np.sqrt(np.maximum(np.diag(g), 0.0))
            if np.any(d <= 0):  # a column that never moves: collinear with anything
                k = int(np.argmin(d))
                r2, pair = 1.0, (kept[k], kept[(k + 1) % len(kept)])
            else:
                corr = g / np.outer(d, d)
                each = (np.full(2, min(corr[0, 1] ** 2, 1.0)) if len(idx) == 2 else  # two columns: R² = r²
                        np.array([_r2(corr, k) for k in range(len(idx))]))
                k = int(np.argmax(each))
                others = np.abs(corr[k]).copy()
                others[k] = -1.0
                r2, pair = float(each[k]), (kept[k], kept[int(np.argmax(others))])
        out.append(FrictionSeparability(joint, kept, joint in one_way, r2, pair, joint in still))
    return tuple(out)


def _orth(m: np.ndarray) -> np.ndarray:
    """Orthonormal basis (columns) of the range of m, singular values below 1e-10 of the largest dropped."""
    if m.size == 0:
        return np.zeros((m.shape[0], 0))
    u, sv, _ = np.linalg.svd(m, full_matrices=False)
    return u[:, sv > 1e-10 * max(float(sv[0]), 1e-300)]


def _directions(a: np.ndarray, p_diag: np.ndarray, has: np.ndarray, base: BaseParameters,
                names: Sequence[str]) -> tuple[PriorDirection, ...]:
    """The prior-decided directions in prior-whitened standard coordinates (see the module docstring)."""
    h, f = np.flatnonzero(has), np.flatnonzero(~has)
    a_hh = a[np.ix_(h, h)]
    e_h = base.E[:, h]
    if len(f):  # parameters without a prior are free: eliminate their information, keep the functionals free of them
        a_hh = a_hh - a[np.ix_(h, f)] @ _scaled_pinv(a[np.ix_(f, f)]) @ a[np.ix_(f, h)]
        u, sv, _ = np.linalg.svd(base.E[:, f], full_matrices=True)
        rank = int(np.sum(sv > 1e-10 * max(float(sv[0]) if sv.size else 0.0, 1e-300)))
        e_h = u[:, rank:].T @ e_h
    root = np.sqrt(p_diag[h])
    q = _orth((e_h / root).T)  # the identifiable subspace of y = √P φ (identity prior)
    if q.shape[1] == 0:
        return ()
    mu, vec = np.linalg.eigh(q.T @ (a_hh / np.outer(root, root)) @ q)
    y = q @ vec  # orthonormal: each column a one-σ prior move of the standard parameters
    out = []
    for i in np.argsort(mu):
        if mu[i] >= PRIOR_DECIDES:
            break
        w = y[:, i] ** 2
        order = [k for k in np.argsort(-w)[:_MOST] if w[k] >= _DOMINANT] or [int(np.argmax(w))]
        out.append(PriorDirection(float(max(mu[i], 0.0)), tuple((names[h[k]], float(w[k])) for k in order)))
    return tuple(out)


def identifiability(regressor: Regressor, ne: NormalEquations, base: BaseParameters, prior_weight: float,
                    one_way: set[str] = frozenset(), still: set[str] = frozenset()) -> Identifiability:
    """The identifiability check of training sums under the fit's prior.

    Args:
        regressor: the fitted regressor (parameter names, nominal values, friction terms).
        ne: the training data's normal equations, columns ``regressor.names``.
        base: the base parameters of ``regressor``.
        prior_weight: the fit's prior weight (relative, as ``--prior``); 0 measures against
            :data:`REFERENCE_PRIOR`.
        one_way: joints moving one way only (:func:`sysid.estimation.diagnostics.one_way_joints`).
        still: joints that do not move (:func:`sysid.estimation.diagnostics.still_joints`).

    Raises:
        InputError: the sums' columns are not the regressor's, or no sample was accumulated.
    """
    if tuple(ne.names) != tuple(regressor.names):
        raise InputError("identifiability: the normal equations' columns are not the regressor's parameters")
    if ne.n_samples == 0:
        raise InputError("identifiability: no training sample was accumulated")
    a = ne.weighted()[0]
    nominal = regressor.nominal()
    reference = not prior_weight > 0
    weight = REFERENCE_PRIOR if reference else float(prior_weight)
    p_diag = np.diag(prior_matrix(regressor.names, nominal, a, weight)[0])
    has = np.isfinite(prior_sigma(regressor.names, nominal)) & (p_diag > 0)
    flat = _flat_rows(base, has)
    e = base.E[:, has]
    c0 = (e / p_diag[has]) @ e.T
    idx = base.base_index
    share = np.full(base.rank, np.nan)
    directions: tuple[PriorDirection, ...] = ()
    if np.any(~flat):
        share[~flat] = np.clip(_shares(a[np.ix_(idx, idx)], c0, flat), 0.0, 1.0)
        directions = _directions(a, p_diag, has, base, regressor.names)
    friction = _friction(regressor, a, set(one_way), set(still))
    return Identifiability(base.names, share, weight, reference, directions, friction)
