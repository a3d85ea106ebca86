"""Payload identification: the ten parameters of a rigid load, the arm held fixed.

A load fixed to link L adds its standard parameters x (10,) to L's, so with the arm's
identified parameters φ_arm (a previous params.json, friction included) the measured torque of
a short log is ``τ = Y (φ_arm + S x) + known + e`` where S (p, 10) selects L's columns. From
the accumulated normal equations ``A = ΣYᵀY``, ``b = ΣYᵀτ`` of the log (same preprocessing as
``sysid fit``) the least-squares load solves ``(SᵀAS) x = Sᵀ(b − A φ_arm)``, and its covariance
is ``σ² (SᵀAS)⁻¹`` with σ² the residual variance against the raw torque.

Only the directions that the log excites are identified: the normalised 10×10 matrix
``SᵀAS`` is decomposed and directions whose eigenvalue falls below :data:`RANK_RTOL` of the
largest are pulled (weakly, as the full fit does) toward a prior guess — a sphere of
:data:`~sysid.model.payload.DEFAULT_RADIUS` at the least-squares COM. Their std is reported as
infinite (null in JSON). With ``consistency="lmi"`` the load is fitted in the log-Cholesky
parameterisation of :mod:`sysid.estimation.consistency`, so it is a real body.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sysid.errors import InputError
from sysid.estimation.consistency import solve_lmi
from sysid.model.payload import DEFAULT_RADIUS, Payload
from sysid.model.physical import link_consistency
from sysid.regressor.normal_equations import NormalEquations
from sysid.regressor.regressor import INERTIAL_NAMES, Regressor

__all__ = ["RANK_RTOL", "PayloadFit", "fit_payload", "payload_columns"]

#: A payload direction is identified when its eigenvalue of the column-normalised SᵀAS is above
#: this fraction of the largest (a condition number of 1e4 in the regressor's columns).
RANK_RTOL: float = 1e-8
#: Weight of the pull of unidentified directions toward the prior, relative to the largest
#: eigenvalue (as the full fit's ``--regularization`` default).
_PULL: float = 1e-6


def payload_columns(regressor: Regressor, link: str) -> np.ndarray:
    """Indices (10,) of the regressor's columns of ``link``.

    Raises:
        InputError: the link is not the child link of an identified joint.
    """
    links = regressor.robot.link_names
    if link not in links:
        raise InputError(f"--payload {link}: not a link of an identified joint; choose one of {list(links)}")
    k = links.index(link)
    return np.arange(10 * k, 10 * k + 10)


@dataclass(frozen=True)
class PayloadFit:
    """An identified payload.

    Attributes:
        payload: the identified body (mass, COM, inertia about the COM).
        phi: (10,) its standard parameters about the link origin; phi_ls: (10,) the
            unconstrained least-squares ones.
        cov: (10, 10) covariance of phi_ls [SI²] (inf on unidentified directions' parameters).
        std: dict of std of ``mass`` [kg], ``com`` (3,) [m], ``inertia`` (3, 3) [kg·m²] and
            ``phi`` (10,), first-order propagation of cov; inf where unidentified.
        rank: identified directions (of 10); condition_number: of the normalised 10 columns.
        identified: (rank, 10) rows spanning the identified directions of phi (unit rows in
            φ coordinates): ``identified @ phi`` is what the data fix.
        sigma: residual std [N·m] per joint against the raw torque; rmse_arm, rmse_fit: (n,)
            RMSE [N·m] of the arm alone and with the payload.
        consistent: pseudo-inertia positive semi-definite.
        n_samples: samples used.
    """

    payload: Payload
    phi: np.ndarray
    phi_ls: np.ndarray
    cov: np.ndarray
    std: dict
    rank: int
    condition_number: float
    identified: np.ndarray
    sigma: float
    rmse_arm: np.ndarray
    rmse_fit: np.ndarray
    consistent: bool
    n_samples: int

    def to_dict(self, joints: tuple[str, ...]) -> dict:
        """The params.json ``payload`` object."""
        def num(a):
            return np.where(np.isfinite(a), a, np.nan).tolist()

        out = self.payload.to_dict()
        out.update({
            "frame": "link frame; inertia about the COM",
            "std": {"mass": num(np.float64(self.std["mass"])), "com": num(self.std["com"]),
                    "inertia": num(self.std["inertia"])},
            "phi": {"names": list(INERTIAL_NAMES), "values": self.phi.tolist(), "std": num(self.std["phi"]),
                    "least_squares": self.phi_ls.tolist()},
            "identified_directions": self.rank, "condition_number": self.condition_number,
            "physically_consistent": self.consistent, "sigma_Nm": self.sigma, "n_samples": self.n_samples,
            "rmse_arm_only": dict(zip(joints, map(float, self.rmse_arm))),
            "rmse_with_payload": dict(zip(joints, map(float, self.rmse_fit))),
        })
        return out


def _derived(phi: np.ndarray) -> np.ndarray:
    """(1 + 3 + 9,) mass, COM, inertia about the COM of a standard vector (10,)."""
    m = phi[0]
    c = phi[1:4] / m
    i_o = np.array([[phi[4], phi[5], phi[7]], [phi[5], phi[6], phi[8]], [phi[7], phi[8], phi[9]]])
    return np.concatenate([[m], c, (i_o - m * (c @ c * np.eye(3) - np.outer(c, c))).ravel()])


def _std(phi: np.ndarray, cov: np.ndarray, null: np.ndarray) -> dict:
    """Std of phi and of mass/COM/inertia by first-order propagation; inf where a null direction enters."""
    h = 1e-7 * np.maximum(np.abs(phi), 1e-6)
    jac = np.stack([(_derived(phi + h[i] * np.eye(10)[i]) - _derived(phi - h[i] * np.eye(10)[i])) / (2 * h[i])
                    for i in range(10)], axis=1)  # (13, 10)
    var = np.einsum("ij,jk,ik->i", jac, cov, jac)
    touches = np.abs(jac @ null.T).max(axis=1, initial=0.0) > 1e-9 * np.abs(jac).max(axis=1) if null.size else \
        np.zeros(13, bool)
    derived = np.where(touches, np.inf, np.sqrt(np.maximum(var, 0.0)))
    phi_touch = np.abs(null).max(axis=0, initial=0.0) > 1e-9 if null.size else np.zeros(10, bool)
    phi_std = np.where(phi_touch, np.inf, np.sqrt(np.maximum(np.diag(cov), 0.0)))
    return {"mass": float(derived[0]), "com": derived[1:4], "inertia": derived[4:].reshape(3, 3), "phi": phi_std}


def fit_payload(regressor: Regressor, ne: NormalEquations, phi_arm: np.ndarray, link: str,
                consistency: str = "lmi", arm_cov: np.ndarray | None = None,
                arm_E: np.ndarray | None = None) -> PayloadFit:
    """Identify the load on ``link`` from a log's normal equations, the arm fixed at ``phi_arm``.

    Args:
        regressor: the arm's regressor (its friction terms those of ``phi_arm``).
        ne: normal equations of the loaded log (:func:`sysid.estimation.dataset_normal_equations`).
        phi_arm: (p,) the arm's identified standard parameters (regressor order).
        link: the link the load is fixed to.
        consistency: ``"lmi"`` (a real body) or ``"none"`` (least squares, regularised).
        arm_cov: (r, r) covariance of the arm's base parameters (params.json
            ``base_parameters.cov``), or None to take the arm as exact.
        arm_E: (r, p) the arm's standard→base map (``base_parameters.E``), with ``arm_cov``.

    The load sits on the columns of its link, so an error of the arm's own estimate of that
    link passes into it one to one: with ``arm_cov`` the covariance adds
    ``J cov_β Jᵀ``, ``J = −(SᵀAS)⁻¹ SᵀA E⁺`` (A φ depends on φ only through β = E φ).

    Raises:
        InputError: unknown link, wrong phi_arm, too few samples, or a log that excites no
            payload direction.
        SolverError: the consistent fit did not converge.
    """
    if consistency not in ("lmi", "none"):
        raise InputError(f"payload consistency must be lmi or none, got {consistency!r}")
    phi_arm = np.asarray(phi_arm, dtype=float)
    if phi_arm.shape != (regressor.n_params,):
        raise InputError(f"arm parameters: expected {regressor.n_params} values, got {phi_arm.shape}; "
                         "give the params.json fitted on this robot with the same friction terms")
    cols = payload_columns(regressor, link)
    n = regressor.n_joints
    rows = ne.n_samples * n
    if rows <= 10:
        raise InputError(f"payload log: {ne.n_samples} samples x {n} joints = {rows} equations for 10 parameters; "
                         "record longer")
    a, b, _ = ne.weighted()
    h = a[np.ix_(cols, cols)]
    rhs = b[cols] - a[cols] @ phi_arm
    d = 1.0 / np.sqrt(np.maximum(np.diag(h), 1e-300))
    hn = h * np.outer(d, d)
    eig, vec = np.linalg.eigh(hn)
    if eig[-1] <= 0:
        raise InputError(f"payload log: the motion does not excite {link} at all; move the joints that carry it "
                         "(sysid excite --payload)")
    keep = eig > RANK_RTOL * eig[-1]
    rank = int(keep.sum())
    cond = float(np.sqrt(eig[-1] / eig[keep][0]))
    inv_n = (vec[:, keep] / eig[keep]) @ vec[:, keep].T  # pseudo-inverse on the identified directions
    x_ls = d * (inv_n @ (d * rhs))
    null_n = vec[:, ~keep].T  # (10 - rank, 10) in normalised coordinates y = x / d
    null = null_n * d[None, :]  # same directions in φ coordinates (x = d y)
    null = null / np.maximum(np.linalg.norm(null, axis=1, keepdims=True), 1e-300)
    ident = (vec[:, keep].T / d[None, :])
    ident = ident / np.linalg.norm(ident, axis=1, keepdims=True)

    # the prior the unidentified directions are pulled to: a sphere at the least-squares COM
    m0 = float(x_ls[0]) if x_ls[0] > 0 and keep.any() else 0.1
    c0 = np.clip(x_ls[1:4] / m0, -1.0, 1.0)
    prior = Payload(link, m0, c0).phi()
    pull = _PULL * eig[-1] * (null_n.T @ null_n) / np.outer(d, d)  # back to φ coordinates
    x_reg = d * np.linalg.solve(hn + _PULL * eig[-1] * null_n.T @ null_n, d * (rhs + pull @ prior)) \
        if rank < 10 else x_ls
    x = x_reg
    if consistency == "lmi":
        # box wide enough to hold any body the data allow; the LMI does the real constraining
        big_m = max(3.0 * abs(x_ls[0]), 3.0 * m0, 1.0)
        length = 1.0  # m: a load's COM and radius of gyration stay within a metre of the link origin
        upper = np.array([big_m, *([big_m * length] * 3), *([big_m * length**2] * 6)])
        lower = np.concatenate([[0.0], -upper[1:]])
        start = Payload(link, min(m0, big_m / 2), np.clip(c0, -0.5, 0.5),
                        np.eye(3) * 0.4 * min(m0, big_m / 2) * DEFAULT_RADIUS**2).phi()
        x = solve_lmi(h + pull, -(rhs + pull @ prior), lower, upper, 1, start)
    phi_fit = phi_arm.copy()
    phi_fit[cols] += x
    ssr = ne.ssr(phi_fit, raw=True)
    sigma2 = float(np.sum(ssr)) / max(rows - rank, 1)
    cov = sigma2 * inv_n * np.outer(d, d)
    if arm_cov is not None:
        arm_E = np.asarray(arm_E, dtype=float)
        arm_cov = np.asarray(arm_cov, dtype=float)
        if arm_E.ndim != 2 or arm_E.shape[1] != regressor.n_params or arm_cov.shape != (arm_E.shape[0],) * 2:
            raise InputError(f"arm covariance: expected (r, r) with E of shape (r, {regressor.n_params}), got "
                             f"{arm_cov.shape} and {arm_E.shape}; give the params.json of this robot's fit")
        jac = -(d[:, None] * inv_n * d[None, :]) @ a[cols] @ np.linalg.pinv(arm_E)  # (10, r)
        cov = cov + jac @ arm_cov @ jac.T
    std = _std(x, cov, null)
    consistent = link_consistency((link,), x)[0].consistent
    payload = Payload.from_phi(link, x) if x[0] > 0 else None
    if payload is None:
        raise InputError(f"payload on {link}: identified mass {x[0]:.3g} kg is not positive; the log does not "
                         "show a load (use --consistency lmi, or a longer excitation)")
    return PayloadFit(payload=payload, phi=x, phi_ls=x_ls, cov=cov, std=std, rank=rank, condition_number=cond,
                      identified=ident, sigma=float(np.sqrt(sigma2)), rmse_arm=ne.rmse(phi_arm),
                      rmse_fit=ne.rmse(phi_fit), consistent=consistent, n_samples=ne.n_samples)
