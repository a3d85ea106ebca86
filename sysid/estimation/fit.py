"""The identification: normal equations -> bounded QP (eq. 7) -> consistency -> uncertainty.

:func:`fit_normal_equations` works on accumulated sums only, so it is the same for one short
recording or a fleet's night of logs; :func:`fit` adds the datasets' preprocessing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from sysid.errors import InputError, SolverError
from sysid.estimation.bounds import Bounds
from sysid.estimation.consistency import LinkConsistency, link_consistency, solve_lmi
from sysid.estimation.qp import QPProblem, QPSolution, solve_qp
from sysid.regressor.base import BaseParameters, base_parameters
from sysid.regressor.normal_equations import NormalEquations
from sysid.regressor.regressor import Regressor

__all__ = ["FitOptions", "FitResult", "Metrics", "fit_normal_equations", "metrics_of"]


@dataclass(frozen=True)
class FitOptions:
    """Settings of the estimation itself (preprocessing is separate).

    Attributes:
        solver: CasADi conic solver (qpoases, osqp, proxqp, daqp, highs).
        weighting: ``"none"`` (ordinary least squares, the paper's eq. 7) or ``"wls"`` (each
            joint's rows weighted by the inverse of its residual variance from a first OLS pass).
        consistency: ``"none"`` (box bounds only) or ``"lmi"`` (every link's pseudo-inertia
            positive definite, see :mod:`sysid.estimation.consistency`).
        regularization: weight of the pull toward nominal in the unidentifiable directions,
            relative to the largest diagonal entry of the scaled normal matrix.
    """

    solver: str = "qpoases"
    weighting: str = "none"
    consistency: str = "none"
    regularization: float = 1e-6

    def __post_init__(self) -> None:
        if self.weighting not in ("none", "wls"):
            raise InputError(f"--weighting must be none or wls, got {self.weighting!r}")
        if self.consistency not in ("none", "lmi"):
            raise InputError(f"--consistency must be none or lmi, got {self.consistency!r}")
        if not (self.regularization >= 0 and math.isfinite(self.regularization)):
            raise InputError(f"regularization must be >= 0, got {self.regularization!r}")


@dataclass(frozen=True)
class Metrics:
    """Torque errors of a parameter vector on one set of normal equations.

    Attributes:
        rmse_per_joint: (n,) RMSE against the raw measured torque [N·m].
        rmse_total: RMSE over all joints' samples [N·m].
        nrmse_per_joint: (n,) RMSE divided by the standard deviation of the joint's torque; NaN
            (``null`` in params.json, with the reason) where the torque is constant.
        n_samples: samples used.
    """

    rmse_per_joint: np.ndarray
    rmse_total: float
    nrmse_per_joint: np.ndarray
    n_samples: int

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
                "n_samples": self.n_samples}


def metrics_of(ne: NormalEquations, phi: np.ndarray) -> Metrics:
    """RMSE and normalised RMSE of phi against the raw torque of ``ne``."""
    rmse = ne.rmse(phi, raw=True)
    std = ne.raw_std()
    # constant torque: its std is round-off of E[τ²] − E[τ]² (~sqrt(M·eps)·|mean|, 1e-6 for 10^4
    # samples), and RMSE/std a ratio of two round-offs (issue 14: 15.6); 1e-5 of the mean is below
    # any current sensor's resolution
    mean = np.abs(ne.sum_raw / ne.n_samples)
    constant = std <= 1e-5 * mean + 1e-12
    nrmse = np.where(constant, np.nan, rmse / np.maximum(std, 1e-300))
    total = float(np.sqrt(np.sum(ne.ssr(phi, raw=True)) / (ne.n_samples * len(ne.joints))))
    return Metrics(rmse, total, nrmse, ne.n_samples)


@dataclass(frozen=True)
class FitResult:
    """Everything a fit produced; :mod:`sysid.export.params` writes it as params.json.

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
        warnings: human-readable warnings (parameters at bounds, barely excited joints, ...).
        options: the estimation settings.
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


def _scales(names: tuple[str, ...], nominal: np.ndarray, bounds: Bounds) -> np.ndarray:
    width = bounds.upper - bounds.lower
    scale = np.where(np.isfinite(width) & (width > 0), 0.5 * width, np.abs(nominal))
    return np.where(scale > 0, scale, 1.0)


def _null_projector(base: BaseParameters, scale: np.ndarray) -> np.ndarray:
    """Projector onto the unidentifiable directions, in scaled coordinates y = φ / scale."""
    e = base.E * scale  # β = E φ = (E diag(s)) y
    rows = np.linalg.qr(e.T)[0]  # orthonormal basis of the identifiable directions
    return np.eye(len(scale)) - rows @ rows.T


def _solve(ne, weights, base, nominal, bounds, options, scale, proj):
    a, b, _ = ne.weighted(weights)
    a_s = a * np.outer(scale, scale)
    lam = options.regularization * float(np.max(np.diag(a_s))) if options.regularization > 0 else 0.0
    reg = lam * proj / np.outer(scale, scale)  # back to φ coordinates
    h = a + reg
    g = -(b + reg @ nominal)
    problem = QPProblem(h, g, bounds.lower.copy(), bounds.upper.copy(), scale)
    return problem, solve_qp(problem, options.solver), lam


def fit_normal_equations(regressor: Regressor, ne: NormalEquations, bounds: Bounds,
                         options: FitOptions = FitOptions(), base: BaseParameters | None = None) -> FitResult:
    """Identify the parameters from accumulated normal equations.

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
    scale = _scales(regressor.names, nominal, bounds)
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
    qp_consistency = link_consistency(regressor.robot.link_names, phi)
    cost = {"rmse_total_qp": metrics_of(ne, phi).rmse_total}
    if options.consistency == "lmi":
        phi = solve_lmi(problem.H, problem.g, bounds.lower, bounds.upper, len(regressor.robot.link_names),
                        np.clip(nominal, bounds.lower, bounds.upper))
        cost["rmse_total_lmi"] = metrics_of(ne, phi).rmse_total
    elif not all(c.consistent for c in qp_consistency):
        # only to report what consistency would cost: a failure here must not fail the fit
        try:
            phi_lmi = solve_lmi(problem.H, problem.g, bounds.lower, bounds.upper, len(regressor.robot.link_names),
                                np.clip(nominal, bounds.lower, bounds.upper))
            cost["rmse_total_lmi"] = metrics_of(ne, phi_lmi).rmse_total
        except SolverError as exc:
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
    warnings = [f"parameter {name} is at its bound" for name in bounds.at_bounds(phi)]
    for j, joint in enumerate(regressor.robot.joints):
        if ne.raw_std()[j] < 3.0 * train.rmse_per_joint[j]:
            warnings.append(f"joint {joint} is barely excited: its torque varies by {ne.raw_std()[j]:.3g} N·m, "
                            f"comparable to the residual {train.rmse_per_joint[j]:.3g} N·m")
    inconsistent = [c.link for c in consistency if not c.consistent]
    if inconsistent:
        warnings.append(f"links {inconsistent} are not physically consistent; use --consistency lmi")
    return FitResult(
        regressor=regressor, phi=phi, nominal=nominal, bounds=bounds, base=base, beta=beta, beta_std=beta_std,
        beta_cov=cov,
        condition_number=cond, qp=qp, problem=problem, train=train, weights=weights, sigma=np.sqrt(ssr / dof),
        consistency=consistency, consistency_cost=cost,
        regularization={"weight": lam, "relative": options.regularization,
                        "directions": int(regressor.n_params - base.rank)},
        warnings=tuple(warnings), options=options,
    )
