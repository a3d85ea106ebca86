"""The identification: normal equations -> bounded QP (eq. 7) -> consistency -> uncertainty.

:func:`fit_normal_equations` works on accumulated sums only, so it is the same for one short
recording or a fleet's night of logs; :func:`fit` adds the datasets' preprocessing.

A prior toward the nominal model (``prior`` > 0) adds ``½ λ Σ_i ((φ_i − φ0_i)/σ_i)²`` with σ from
:func:`sysid.estimation.bounds.prior_sigma` and ``λ = prior · mean_i(A_ii σ_i²)`` (relative to
the data's own weight, so one value means the same on a short and a long log). Each
parameter's move from nominal is reported in those σ.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from sysid.errors import InputError, SolverError
from sysid.estimation.bounds import Bounds, prior_sigma
from sysid.estimation.poor_fit import noise_floor_estimate, poor_fit_warnings
from sysid.estimation.consistency import solve_lmi
from sysid.estimation.entropic import entropic_record, entropic_solution, n_links_of, projection_warning
from sysid.estimation.prior_path import solve_prior_path
from sysid.estimation.box_qp import ACTIVE_SET, active_bounds, solve, solve_inside_bounds
from sysid.estimation.qp import QPProblem, QPSolution
from sysid.median import median
from sysid.model.physical import LinkConsistency, link_consistency
from sysid.regressor.base import BaseParameters, base_parameters
from sysid.regressor.normal_equations import NormalEquations
from sysid.regressor.regressor import Regressor

#: The largest prior weight: relative to the data's own scale, beyond it the data weigh less than
#: double precision resolves (and larger weights overflow the QP's matrices).
MAX_PRIOR = 1e12

__all__ = ["MAX_PRIOR", "FitOptions", "FitResult", "Metrics", "fit_normal_equations", "metrics_of", "prior_matrix",
           "qp_estimate",
           "qp_estimates"]


@dataclass(frozen=True)
class FitOptions:
    """Settings of the estimation itself (preprocessing is separate).

    Attributes:
        solver: ``active-set`` (numpy, exact on the box, qpOASES where it cannot decide:
            :mod:`sysid.estimation.box_qp`) or a CasADi conic solver (qpoases, osqp, proxqp, daqp, highs).
        weighting: ``"none"`` (ordinary least squares, the paper's eq. 7) or ``"wls"`` (each
            joint's rows weighted by the inverse of its residual variance from a first OLS pass).
        consistency: ``"none"`` (box bounds only) or ``"lmi"`` (every link's pseudo-inertia
            positive definite, see :mod:`sysid.estimation.consistency`).
        regularization: weight of the pull toward nominal in the unidentifiable directions,
            relative to the largest diagonal entry of the scaled normal matrix.
        prior: weight of the prior toward nominal on every parameter that has one (see the
            module docstring; 0: none). ``sysid fit --prior auto`` chooses it by
            cross-validation (:mod:`sysid.estimation.select`) and passes the number here.
        prior_metric: ``"euclidean"`` (the diagonal prior of the module docstring) or
            ``"entropic"``: the links' log-det divergence from their nominal pseudo-inertia
            (:mod:`sysid.estimation.entropic`, weight ``prior`` × the same λ scale), the Euclidean
            prior on friction and armature only; its fit is consistent without the LMI step.
    """

    solver: str = ACTIVE_SET
    weighting: str = "none"
    consistency: str = "none"
    regularization: float = 1e-6
    prior: float = 0.0
    prior_metric: str = "euclidean"

    def __post_init__(self) -> None:
        if self.prior_metric not in ("euclidean", "entropic"):
            raise InputError(f"--prior-metric must be euclidean or entropic, got {self.prior_metric!r}")
        if self.weighting not in ("none", "wls"):
            raise InputError(f"--weighting must be none or wls, got {self.weighting!r}")
        if self.consistency not in ("none", "lmi"):
            raise InputError(f"--consistency must be none or lmi, got {self.consistency!r}")
        if not (self.regularization >= 0 and math.isfinite(self.regularization)):
            raise InputError(f"regularization must be >= 0, got {self.regularization!r}")
        if not (0 <= self.prior <= MAX_PRIOR):
            raise InputError(f"--prior {self.prior:.6g}: expected auto or a weight in [0, {MAX_PRIOR:g}] (relative to "
                             "the data: 1e6 already means the nominal model); e.g. --prior 0.01")


@dataclass(frozen=True)
class Metrics:
    """Torque errors of a parameter vector on one set of normal equations.

    Attributes:
        rmse_per_joint: (n,) RMSE against the raw measured torque [N·m].
        rmse_total: RMSE over all joints' samples [N·m].
        nrmse_per_joint: (n,) RMSE divided by the standard deviation of the joint's torque; NaN
            (``null`` in params.json, with the reason) where the torque is constant.
        n_samples: samples used.
        relative_error: ‖τ̂ − τ‖ / ‖τ‖ over all joints' samples (raw measured torque).
    """

    rmse_per_joint: np.ndarray
    rmse_total: float
    nrmse_per_joint: np.ndarray
    n_samples: int
    relative_error: float = math.nan

    def to_dict(self, joints: tuple[str, ...]) -> dict:
        """JSON-friendly form keyed by joint name."""
        return {"rmse_total": self.rmse_total,
                "rmse_per_joint": dict(zip(joints, map(float, self.rmse_per_joint))),
                "nrmse_per_joint": {j: float(v) if math.isfinite(v) else None
                                    for j, v in zip(joints, self.nrmse_per_joint)},
                **({"nrmse_null": {j: "the joint's torque is constant (its std is below 1e-5 of its mean): a "
                                      "normalised RMSE is undefined, see rmse_per_joint"
                                   for j, v in zip(joints, self.nrmse_per_joint) if not math.isfinite(v)}}
                   if not np.isfinite(self.nrmse_per_joint).all() else {}),
                "relative_error": self.relative_error, "n_samples": self.n_samples}


def metrics_of(ne: NormalEquations, phi: np.ndarray) -> Metrics:
    """RMSE and normalised RMSE of phi against the raw torque of ``ne``."""
    rmse = ne.rmse(phi, raw=True)
    std = ne.raw_std()
    # constant torque: its std is round-off of E[τ²] − E[τ]² (~sqrt(M·eps)·|mean|, 1e-6 for 10^4
    # samples), and RMSE/std a ratio of two round-offs (15.6); 1e-5 of the mean is below
    # any current sensor's resolution
    mean = np.abs(ne.sum_raw / ne.n_samples)
    constant = std <= 1e-5 * mean + 1e-12
    nrmse = np.where(constant, np.nan, rmse / np.maximum(std, 1e-300))
    ssr = float(np.sum(ne.ssr(phi, raw=True)))
    total = float(np.sqrt(ssr / (ne.n_samples * len(ne.joints))))
    energy = float(np.sum(ne.ttt_raw))
    return Metrics(rmse, total, nrmse, ne.n_samples, math.sqrt(ssr / energy) if energy > 0 else math.nan)


@dataclass(frozen=True)
class FitResult:
    """Everything a fit produced; :func:`sysid.estimation.identified_model` makes it the identified model.

    Attributes:
        regressor: the regressor (robot, parameter names, friction model).
        phi: (p,) identified standard parameters.
        nominal: (p,) the nominal parameters.
        bounds: the box bounds used.
        base: the base parameters (structural, from random states).
        beta: (r,) identified base parameters, ``base.E @ phi``.
        beta_std: (r,) their standard deviations, from σ²(W_bᵀW_b)⁻¹.
        beta_cov: (r, r) their covariance σ²(W_bᵀW_b)⁻¹ [SI units squared].
        condition_number: of the base regressor on the training data (columns scaled to unit norm).
        qp: the verified QP solution (before the consistency step).
        problem: the QP that was solved (normal matrix plus regularisation, bounds, scales).
        train: metrics on the training data.
        weights: (n,) per-joint weights used (ones for OLS).
        sigma: (n,) per-joint residual standard deviation [N·m] (filtered torque).
        consistency: per-link pseudo-inertia check of ``phi``.
        consistency_cost: RMSE increase [N·m] of enforcing consistency (0 when already consistent),
            and the RMSE of each variant.
        regularization: weight used and number of regularised directions.
        prior: the prior toward nominal: relative weight, absolute λ, and per parameter its σ
            and the move (φ − φ0)/σ.
        warnings: human-readable warnings (parameters at bounds, barely excited joints, ...).
        options: the estimation settings.
        noise_floor: (n,) the torque noise floor estimated from the training sums [N·m]
            (:mod:`sysid.estimation.poor_fit`), None when the torque was not filtered.
    """

    regressor: Regressor
    phi: np.ndarray
    nominal: np.ndarray
    bounds: Bounds
    base: BaseParameters
    beta: np.ndarray
    beta_std: np.ndarray
    beta_cov: np.ndarray
    condition_number: float
    qp: QPSolution
    problem: QPProblem
    train: Metrics
    weights: np.ndarray
    sigma: np.ndarray
    consistency: tuple[LinkConsistency, ...]
    consistency_cost: dict
    regularization: dict
    warnings: tuple[str, ...]
    options: FitOptions
    validation: tuple[tuple[str, Metrics], ...] = field(default=())
    prior: dict = field(default_factory=dict)
    noise_floor: np.ndarray | None = None

    @property
    def physically_consistent(self) -> bool:
        """Whether every link of phi is physically consistent."""
        return all(c.consistent for c in self.consistency)

    @property
    def beta_rel_std(self) -> np.ndarray:
        """(r,) relative standard deviation of each base parameter, in percent."""
        return 100.0 * self.beta_std / np.maximum(np.abs(self.beta), 1e-300)

    def predict(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """Predicted joint torque [N·m] (N, n) of the identified model, known armature included."""
        return self.regressor.torque(q, dq, ddq, self.phi)


def _scales(names: tuple[str, ...], nominal: np.ndarray, bounds: Bounds, a: np.ndarray) -> np.ndarray:
    """Variable scales: half the box where there is one, else the prior's physical σ, else the
    scale that gives the parameter the median scaled diagonal of the others (Jacobi)."""
    width = bounds.upper - bounds.lower
    sigma = prior_sigma(names, nominal)
    scale = np.where(np.isfinite(width) & (width > 0), 0.5 * width, np.where(np.isfinite(sigma), sigma, 0.0))
    diag = np.maximum(np.diag(a), 0.0)
    known = (scale > 0) & (diag > 0)
    level = median(diag[known] * scale[known] ** 2) if np.any(known) else 1.0
    jacobi = np.sqrt(level / np.where(diag > 0, diag, np.inf))
    scale = np.where(scale > 0, scale, jacobi)
    return np.where(scale > 0, scale, 1.0)


def _null_projector(base: BaseParameters, scale: np.ndarray) -> np.ndarray:
    """Projector onto the unidentifiable directions, in scaled coordinates y = φ / scale: those are
    ``diag(1/s) N`` (N: :meth:`BaseParameters.null_space`, φ = s·y), orthonormalised (a QR of p × (p − r),
    not of the identifiable p × r: a third of the time for 12-joint ever6, the same projector to 4e-15)."""
    if len(base.dependent_index) == 0:
        return np.zeros((len(scale), len(scale)))
    rows = np.linalg.qr(base.null_space() / np.asarray(scale, dtype=float)[:, None])[0]
    return rows @ rows.T


def prior_matrix(names: tuple[str, ...], nominal: np.ndarray, a: np.ndarray, weight: float) -> tuple[np.ndarray, float]:
    """(p, p) diagonal ``λ/σ_i²`` of the prior toward nominal, and λ (see the module docstring)."""
    sigma = prior_sigma(names, nominal)
    has = np.isfinite(sigma)
    if weight <= 0 or not np.any(has):
        return np.zeros_like(a), 0.0
    lam = weight * float(np.mean(np.diag(a)[has] * sigma[has] ** 2))
    return np.diag(np.where(has, lam / np.where(has, sigma, 1.0) ** 2, 0.0)), lam


def _problem(ne, weights, nominal, bounds, options, scale, proj) -> tuple[QPProblem, float]:
    a, b, _ = ne.weighted(weights)
    a_s = a * np.outer(scale, scale)
    lam = options.regularization * float(np.max(np.diag(a_s))) if options.regularization > 0 else 0.0
    reg = lam * proj / np.outer(scale, scale)  # back to φ coordinates
    prior, _ = prior_matrix(ne.names, nominal, a, options.prior)
    if options.prior_metric == "entropic":  # the links' prior is the divergence (solve_entropic), not this
        n_in = 10 * n_links_of(ne.names)
        prior[:n_in, :n_in] = 0.0
    h = a + reg + prior
    g = -(b + (reg + prior) @ nominal)
    return QPProblem(h, g, bounds.lower.copy(), bounds.upper.copy(), scale), lam


def _solve(ne, weights, base, nominal, bounds, options, scale, proj):
    problem, lam = _problem(ne, weights, nominal, bounds, options, scale, proj)
    if options.prior_metric == "entropic" and options.prior > 0:
        # --- entropic prior: Newton's method on the smooth objective (sysid.estimation.entropic) ---
        weight = options.prior * prior_matrix(ne.names, nominal, ne.weighted(weights)[0], 1.0)[1]
        return problem, entropic_solution(problem, nominal, n_links_of(ne.names), weight), lam
    return problem, solve(problem, options.solver), lam


def _consistent(problem, bounds, links, start, scale, phi_qp, qp_consistency):
    """The LMI fit, retried from the QP's answer projected onto consistent links when ipopt
    stalls from the nominal start; a QP answer that is already consistent is the LMI optimum."""
    from sysid.estimation.consistency import nearest_consistent

    if all(c.consistent for c in qp_consistency):
        return phi_qp, None
    try:
        return solve_lmi(problem.H, problem.g, bounds.lower, bounds.upper, len(links), start, scale=2.0 * scale), None
    except SolverError as first:
        retry = phi_qp.copy()
        for k in range(len(links)):
            retry[10 * k: 10 * k + 10] = nearest_consistent(phi_qp[10 * k: 10 * k + 10])
        try:
            phi = solve_lmi(problem.H, problem.g, bounds.lower, bounds.upper, len(links), retry, scale=2.0 * scale)
        except SolverError:
            raise first from None
        return phi, f"lmi-restart: {first}; converged when restarted from the projected QP answer"


def qp_estimate(regressor: Regressor, ne: NormalEquations, bounds: Bounds, options: FitOptions,
                base: BaseParameters) -> np.ndarray:
    """(p,) the QP's parameters only (no consistency step, no uncertainty): the cheap fit that
    cross-validation repeats per fold (:mod:`sysid.estimation.select`)."""
    nominal = regressor.nominal()
    scale = _scales(regressor.names, nominal, bounds, ne.weighted()[0])
    proj = _null_projector(base, scale)
    problem, _ = _problem(ne, np.ones(len(ne.joints)), nominal, bounds, options, scale, proj)  # rows: n, or 1 pooled
    if options.prior_metric == "entropic" and options.prior > 0:
        return _solve(ne, np.ones(len(ne.joints)), base, nominal, bounds, options, scale, proj)[1].x
    return solve_inside_bounds(problem, options.solver)


def qp_estimates(regressor: Regressor, ne: NormalEquations, bounds: Bounds, options: FitOptions,
                 base: BaseParameters, priors: Sequence[float],
                 active: dict[int, np.ndarray] | None = None) -> list[np.ndarray | None]:
    """:func:`qp_estimate` for each prior weight of ``priors`` on the same normal equations.

    The variable scales and the null-space projector depend on the data and the bounds, not on
    the weight, so they are built once; the weights share one eigen-decomposition of the
    unbounded block (:func:`sysid.estimation.prior_path.solve_prior_path`), and a weight it
    cannot solve is one small QP of its own. Cross-validation solves every fold for every
    candidate weight (:func:`sysid.estimation.select.cv_scores`).

    ``active`` carries each weight's active bounds from one call to the next (the folds of one
    cross-validation: neighbouring problems mostly share them; each is checked by KKT).

    Returns:
        (p,) parameters per weight, in order; None where that QP failed.
    """
    nominal = regressor.nominal()
    scale = _scales(regressor.names, nominal, bounds, ne.weighted()[0])
    proj = _null_projector(base, scale)
    weights = np.ones(len(ne.joints))  # the rows the sums have (one for folds pooled over joints)
    # H(w) = H₀ + w·D with D the unit-weight prior (diagonal): one eigen-decomposition for all weights
    base_problem, _ = _problem(ne, weights, nominal, bounds, replace(options, prior=0.0), scale, proj)
    d = np.diag(prior_matrix(ne.names, nominal, ne.weighted(weights)[0], 1.0)[0])
    path = solve_prior_path(base_problem.H, base_problem.g, d, -d * nominal, bounds.lower, bounds.upper, scale,
                            [float(w) for w in priors], active)
    out: list[np.ndarray | None] = []
    guess = None  # the previous weight's active bounds: neighbouring weights mostly share them
    for k, w in enumerate(priors):
        if path is not None and path[k] is not None:
            out.append(path[k])
            continue
        problem, _ = _problem(ne, weights, nominal, bounds, replace(options, prior=float(w)), scale, proj)
        try:
            x = solve_inside_bounds(problem, options.solver, guess=guess)
        except SolverError:
            out.append(None)
            continue
        out.append(x)
        guess = active_bounds(problem, x)
    return out


def fit_normal_equations(regressor: Regressor, ne: NormalEquations, bounds: Bounds,
                         options: FitOptions = FitOptions(), base: BaseParameters | None = None,
                         noise_kept: float | None = None) -> FitResult:
    """Identify the parameters from accumulated normal equations.

    Args:
        noise_kept: the fraction of white noise's variance the torque filter of ``ne`` keeps
            (:func:`sysid.signals.filtering.noise_pass_fraction`), for the noise floor estimate
            the ``poor-fit`` warning judges the residual against (:mod:`sysid.estimation.poor_fit`);
            None: not filtered, the torque's spread is the reference.

    Raises:
        InputError: fewer samples than base parameters.
        SolverError: the QP or the consistency step failed.
    """
    base = base or base_parameters(regressor)
    n = regressor.n_joints
    rows = ne.n_samples * n
    if rows <= base.rank:
        raise InputError(
            f"{ne.n_samples} samples x {n} joints = {rows} equations for {base.rank} base parameters; "
            "record longer (at least a few periods of the excitation)"
        )
    nominal = regressor.nominal()
    scale = _scales(regressor.names, nominal, bounds, ne.weighted()[0])
    proj = _null_projector(base, scale)
    weights = np.ones(n)
    problem, qp, lam = _solve(ne, weights, base, nominal, bounds, options, scale, proj)
    dof = max(ne.n_samples - base.rank / n, 1.0)
    if options.weighting == "wls":
        var = np.maximum(ne.ssr(qp.x, raw=True) / dof, 1e-300)
        weights = 1.0 / var
        weights = weights / weights.max()
        problem, qp, lam = _solve(ne, weights, base, nominal, bounds, options, scale, proj)
    phi = qp.x
    warnings = [qp.warning] if qp.warning else []
    links = regressor.robot.link_names
    bad_prior = [c for c in link_consistency(links, nominal) if not c.consistent]
    if bad_prior and options.prior_metric == "entropic" and options.prior > 0:
        warnings.append(projection_warning(bad_prior))
    elif bad_prior:
        warnings.append(
            "prior-inconsistent: nominal inertias of " + ", ".join(
                f"{c.link} (pseudo-inertia eigenvalue {c.min_eigenvalue:.3g})" for c in bad_prior)
            + " are not physically consistent; the consistent fit starts from their nearest consistent "
              "projection (fix the URDF to trust it as a prior)")
    qp_consistency = link_consistency(links, phi)
    cost = {"rmse_total_qp": metrics_of(ne, phi).rmse_total}
    start = np.clip(nominal, bounds.lower, bounds.upper)
    if options.consistency == "lmi":
        phi, note = _consistent(problem, bounds, links, start, scale, phi, qp_consistency)
        if note:
            warnings.append(note)
        cost["rmse_total_lmi"] = metrics_of(ne, phi).rmse_total
    elif not all(c.consistent for c in qp_consistency):
        # only to report what consistency would cost: a failure here must not fail the fit
        try:
            phi_lmi = solve_lmi(problem.H, problem.g, bounds.lower, bounds.upper, len(links), start,
                                scale=2.0 * scale)
            cost["rmse_total_lmi"] = metrics_of(ne, phi_lmi).rmse_total
        except (SolverError, np.linalg.LinAlgError) as exc:
            cost["rmse_total_lmi"] = None
            cost["lmi_error"] = str(exc)
    else:
        cost["rmse_total_lmi"] = cost["rmse_total_qp"]
    lmi_rmse = cost["rmse_total_lmi"]
    cost["rmse_increase"] = None if lmi_rmse is None else lmi_rmse - cost["rmse_total_qp"]
    consistency = tuple(link_consistency(regressor.robot.link_names, phi))

    # Uncertainty of the base parameters: cov(β) = σ² (W_bᵀ W W_b)⁻¹ with the fit's weights.
    # σ² comes from the residual against the RAW torque: filtered residuals are coloured and
    # their variance understates the white measurement noise by the filter's bandwidth.
    a_w, _, _ = ne.weighted(weights)
    ab = a_w[np.ix_(base.base_index, base.base_index)]
    ssr = ne.ssr(phi, raw=True)
    sigma2 = float(weights @ ssr) / max(rows - base.rank, 1)
    d = 1.0 / np.sqrt(np.maximum(np.diag(ab), 1e-300))
    abn = ab * np.outer(d, d)
    cond = float(np.sqrt(np.linalg.cond(abn)))
    cov = sigma2 * (np.linalg.pinv(abn) * np.outer(d, d))
    beta = base.E @ phi
    beta_std = np.sqrt(np.maximum(np.diag(cov), 0.0))

    train = metrics_of(ne, phi)
    at = bounds.at_bounds(phi)
    if at:
        warnings.append(f"at-bound: {len(at)} parameter(s) end at a bound of {bounds.description.split(':')[0]!r}: "
                        f"{', '.join(at[:8])}{' ...' if len(at) > 8 else ''}; the box, not the data, sets them")
    floor = noise_floor_estimate(ne, phi, noise_kept)
    warnings.extend(poor_fit_warnings(regressor.robot.joints, train.rmse_per_joint, ne.raw_std(), floor))
    inconsistent = [c.link for c in consistency if not c.consistent]
    if inconsistent:
        warnings.append(f"links {inconsistent} are not physically consistent; use --consistency lmi")
    sigma_p = prior_sigma(regressor.names, nominal)
    _, lam_prior = prior_matrix(regressor.names, nominal, ne.weighted(weights)[0], options.prior)
    moves = {name: float((v - v0) / sg) for name, v, v0, sg in zip(regressor.names, phi, nominal, sigma_p)
             if np.isfinite(sg)}
    prior = {"weight": options.prior, "lambda": lam_prior,
             "sigma": {n: float(sg) for n, sg in zip(regressor.names, sigma_p) if np.isfinite(sg)},
             "move_sigma": moves,
             "meaning": "sigma: the half-width of a 100 % box (mass; mass x radius of gyration; largest inertia); "
                        "move_sigma = (value - nominal) / sigma", "metric": options.prior_metric}
    if options.prior_metric == "entropic" and options.prior > 0:
        prior.update(entropic_record(phi, nominal, n_links_of(regressor.names)))
    return FitResult(
        regressor=regressor, phi=phi, nominal=nominal, bounds=bounds, base=base, beta=beta, beta_std=beta_std,
        beta_cov=cov,
        condition_number=cond, qp=qp, problem=problem, train=train, weights=weights, sigma=np.sqrt(ssr / dof),
        consistency=consistency, consistency_cost=cost,
        regularization={"weight": lam, "relative": options.regularization,
                        "directions": int(regressor.n_params - base.rank)},
        warnings=tuple(warnings), options=options, prior=prior, noise_floor=floor,
    )
