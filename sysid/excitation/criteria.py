"""How well a trajectory excites the base parameters: condition number and D-optimality.

Both figures come from the base regressor W stacked along the trajectory (eq. 5 restricted to
the base columns, shape (M·n, r)), with **every column scaled to unit Euclidean norm** over the
trajectory: ``W_n = W · diag(1/‖w_k‖)``. The scaling makes the figures independent of the
units of the parameters (a mass in kg and an inertia in kg·m² weigh alike) and of the number
of samples, so the paper preset and an optimised trajectory are compared on equal terms —
both always through :func:`excitation_quality`.

* condition number ``κ = σ_max(W_n)/σ_min(W_n)`` (1 is ideal; smaller is better);
* D-optimality ``log det(W_nᵀ W_n)``, the log-determinant of the normalised information
  matrix (a correlation matrix: at most 0, reached by orthogonal columns; larger is better).

A column that the trajectory does not excite at all gives κ = inf and log det = -inf.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sysid.errors import InputError, JointMismatchError
from sysid.excitation.trajectory import Trajectory
from sysid.regressor.base import BaseParameters
from sysid.regressor.regressor import Regressor

__all__ = ["ExcitationQuality", "normalized_information", "excitation_quality", "spectrum_criteria"]


@dataclass(frozen=True)
class ExcitationQuality:
    """Excitation figures of a trajectory.

    Attributes:
        condition_number: κ of the column-normalised stacked base regressor (>= 1, may be inf).
        log_det: D-optimality, log det of the normalised information matrix (<= 0, may be -inf).
        n_base: number of base parameters r.
        n_rows: rows of the stacked regressor M·n.
    """

    condition_number: float
    log_det: float
    n_base: int
    n_rows: int

    def __post_init__(self) -> None:
        if not (self.condition_number >= 1.0 - 1e-9 or math.isnan(self.condition_number)):
            raise InputError(f"condition number must be >= 1, got {self.condition_number!r}")
        if self.n_base < 1 or self.n_rows < 1:
            raise InputError(f"need n_base >= 1 and n_rows >= 1, got {self.n_base}, {self.n_rows}")

    def to_dict(self) -> dict:
        """JSON-friendly figures with the scaling stated."""
        return {"condition_number": self.condition_number, "log_det_information": self.log_det,
                "n_base": self.n_base, "n_rows": self.n_rows,
                "scaling": "base-regressor columns scaled to unit Euclidean norm over the trajectory"}


def normalized_information(w_base: np.ndarray) -> np.ndarray:
    """``W_nᵀ W_n`` with unit-norm columns: a correlation matrix, shape (r, r).

    Args:
        w_base: (rows, r) stacked base regressor (any units per column).

    Returns:
        (r, r) matrix with unit diagonal (zero rows/columns where a column of W is zero).
    """
    w = np.asarray(w_base, dtype=float)
    if w.ndim != 2:
        raise InputError(f"stacked regressor must be 2-D (rows, r), got shape {w.shape}")
    info = w.T @ w
    d = np.sqrt(np.diag(info))
    scale = np.where(d > 0.0, 1.0 / np.where(d > 0.0, d, 1.0), 0.0)
    return info * scale[:, None] * scale[None, :]


def spectrum_criteria(w_base: np.ndarray) -> tuple[float, float]:
    """κ and log det of a stacked base regressor after unit-norm column scaling.

    Computed from the singular values of W_n (not from the eigenvalues of W_nᵀW_n, which would
    square the condition number and lose half the digits).

    Args:
        w_base: (rows, r) stacked base regressor.

    Returns:
        (κ = σ_max/σ_min of W_n, log det(W_nᵀW_n) = 2 Σ log σ); (inf, -inf) when singular.
    """
    w = np.asarray(w_base, dtype=float)
    if w.ndim != 2 or w.shape[0] < w.shape[1]:
        raise InputError(f"stacked regressor must be (rows, r) with rows >= r, got shape {w.shape}")
    norms = np.linalg.norm(w, axis=0)
    if np.any(norms == 0.0):
        return math.inf, -math.inf
    sigma = np.linalg.svd(w / norms, compute_uv=False)
    if sigma[-1] <= sigma[0] * 1e-15:  # numerically singular
        return math.inf, -math.inf
    return float(sigma[0] / sigma[-1]), float(2.0 * np.sum(np.log(sigma)))


def excitation_quality(regressor: Regressor, base: BaseParameters, trajectory: Trajectory) -> ExcitationQuality:
    """The condition number and D-optimality of a trajectory (the one function for every preset).

    Args:
        regressor: the standard regressor of the robot.
        base: its base parameters (which columns are base).
        trajectory: the samples; joints must match the regressor's.
    """
    if tuple(trajectory.joints) != tuple(regressor.robot.joints):
        raise JointMismatchError(f"trajectory joints {list(trajectory.joints)} differ from the robot's "
                         f"{list(regressor.robot.joints)}")
    w = base.reduce(regressor.stacked(trajectory.q, trajectory.dq, trajectory.ddq))
    kappa, logdet = spectrum_criteria(w)
    return ExcitationQuality(kappa, logdet, base.rank, w.shape[0])
