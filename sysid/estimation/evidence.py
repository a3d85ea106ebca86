"""The entropic prior's weight from the training data by evidence (type-II maximum likelihood).

The fit minimises ``½‖r(φ)‖² + λ·R(φ)`` with ``R`` the prior's distance from the nominal (the
links' entropic divergence, :mod:`sysid.estimation.entropic`, plus the scaled Euclidean
prior on friction and armature). Read as a Bayesian model, the torque residuals are white
with variance σ² and the prior density is ``∝ exp(−α R(φ))``, so ``λ = α σ²``. MacKay's
evidence framework (MacKay 1992, "Bayesian interpolation"; Bishop, *PRML* §3.5) chooses α and
σ² that maximise the marginal likelihood of the data under the Laplace approximation around
the estimate φ̂, with the prior's Hessian ``H_R`` at φ̂ held constant (the "constant
pullback": the prior is replaced by the Gaussian of that Hessian, whose log normaliser is
``(k/2) log α``). Setting the derivatives of the log evidence to zero gives the fixed-point
updates::

    γ = k − λ tr((A + λ H_R)⁻¹ H_R)      (the well-determined parameters; k: those with a prior)
    α = γ / (2 R(φ̂)),  σ² = ‖r(φ̂)‖² / (N − γ),  λ = α σ²

iterated with a re-fit at each new λ until λ moves by less than :data:`RTOL`. ``A`` is the
normal matrix of the filtered torque the fit uses and N its number of rows (samples × joints).

What the approximation ignores: active bounds (a friction parameter held at zero counts as
data-determined), and the residuals' colour: the filtered torque's residuals are correlated over
the filter's impulse response and the model's own error is not noise, so N overstates the
independent rows and the evidence trusts the data more than cross-validation over whole files
would. :mod:`tests.kinova_priors` measures both rules on real logs: on the Kinova Gen3 logs the
evidence settles at relative weights of 1e-6–1e-5 where the held-out error is worse than
cross-validation's choice, so ``--prior auto`` uses the cross-validation of
:mod:`sysid.estimation.entropic_choice` and this one only when the training data are too short
to cut into two blocks.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from sysid.errors import SolverError
from sysid.estimation.bounds import Bounds, prior_sigma
from sysid.estimation.entropic import consistent_nominal, divergence_terms, n_links_of
from sysid.estimation.fit import MAX_PRIOR, FitOptions, prior_matrix, qp_estimate
from sysid.regressor.base import BaseParameters
from sysid.regressor.normal_equations import NormalEquations
from sysid.regressor.regressor import Regressor

__all__ = ["EVIDENCE_START", "RTOL", "evidence_weight", "evidence_update"]

#: The relative weight the iteration starts from (the middle of --prior auto's candidates).
EVIDENCE_START: float = 1e-2
#: The iteration stops when the weight moves by less than this fraction (its effect on the fit
#: is far below the held-out differences between candidates).
RTOL: float = 0.01
_MAX_ITER = 40


def evidence_update(ne: NormalEquations, phi: np.ndarray, nominal: np.ndarray, weight: float) -> tuple[float, dict]:
    """One MacKay update of the relative weight from the estimate ``phi`` fitted with it.

    Args:
        ne: the training sums the estimate was fitted on.
        phi: (p,) the estimate at ``weight``.
        nominal: (p,) the nominal parameters (inconsistent links projected, as the fit does).
        weight: the relative weight phi was fitted with (λ = weight × the prior's unit scale).

    Returns:
        The updated relative weight, and a record of γ, k, σ² and R(φ̂).
    """
    names = ne.names
    n_links = n_links_of(names)
    n_in = 10 * n_links
    a = ne.weighted()[0]
    unit_matrix, unit = prior_matrix(names, nominal, a, 1.0)  # λ per unit weight; diag λ/σ² per unit weight
    centre, _ = consistent_nominal(nominal, n_links)
    value, _, blocks = divergence_terms(phi, centre, n_links)
    hp = np.zeros_like(a)
    for k in range(n_links):
        hp[10 * k:10 * k + 10, 10 * k:10 * k + 10] = blocks[k]
    sigma = prior_sigma(names, nominal)
    rest = np.arange(n_in, len(names))
    has = np.isfinite(sigma[rest])
    hp[rest[has], rest[has]] = 1.0 / sigma[rest[has]] ** 2
    distance = value + 0.5 * float(np.sum(((phi[rest[has]] - nominal[rest[has]]) / sigma[rest[has]]) ** 2))
    lam = weight * unit
    m = a + lam * hp
    d = 1.0 / np.sqrt(np.maximum(np.diag(m), 1e-300))
    solved = np.linalg.solve(m * np.outer(d, d), (hp * d[:, None]) * d[None, :])  # (D M D)⁻¹ (D H D)
    k_prior = n_in + int(has.sum())
    gamma = float(np.clip(k_prior - lam * np.trace(solved), 0.0, k_prior))
    rows = ne.n_samples * len(ne.joints)
    ssr = float(np.sum(ne.ssr(phi)))
    sigma2 = ssr / max(rows - gamma, 1.0)
    alpha = gamma / max(2.0 * distance, 1e-300)
    new = float(np.clip(alpha * sigma2 / unit, 1e-10, MAX_PRIOR))
    return new, {"gamma": gamma, "k": k_prior, "sigma2": sigma2, "distance": distance, "rows": rows}


def evidence_weight(regressor: Regressor, ne: NormalEquations, bounds: Bounds, options: FitOptions,
                    base: BaseParameters, start: float = EVIDENCE_START) -> tuple[float, dict]:
    """The relative weight of the entropic prior at the evidence's fixed point.

    Args:
        regressor, ne, bounds, options, base: the fit's (``options.prior_metric`` is set to entropic).
        start: the relative weight the iteration starts from.

    Returns:
        The weight, and a record for params.json (rule, iterations, γ, k, σ², the path of weights).

    Raises:
        SolverError: a fit of the iteration failed.
    """
    options = replace(options, prior_metric="entropic", weighting="none")
    nominal = regressor.nominal()
    weight, path, info = start, [], {}
    for _ in range(_MAX_ITER):
        phi = qp_estimate(regressor, ne, bounds, replace(options, prior=weight), base)
        new, info = evidence_update(ne, phi, nominal, weight)
        path.append(new)
        if abs(math.log(new / weight)) < RTOL:
            weight = new
            break
        weight = new
    else:
        raise SolverError(f"evidence for the prior weight did not settle in {_MAX_ITER} updates (last {path[-3:]}); "
                          "give --prior")
    return weight, {"rule": "evidence (MacKay, Laplace approximation with the prior's Hessian at the estimate)",
                    "weight": weight, "iterations": len(path), "path": path, **info}
