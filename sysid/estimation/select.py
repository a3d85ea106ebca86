"""Choices made from the training data itself: cut-off and prior weight by cross-validation.

The folds are the training files when there are several (different trajectories: the honest
test of what a fit must do, predict motion it was not fitted on), else contiguous time blocks
of the one file (cut from the fit's own windows, see
:func:`sysid.estimation.accumulate.dataset_normal_equations`). Each fold in turn is held out,
the others fitted (the QP alone: no consistency step, which is the costly part) and the held-out
torque predicted; :mod:`sysid.estimation.pipeline` scores every (cut-off, prior) pair on the
same samples (one trim: the longest candidate's settling, which the fit then keeps too). The
score is the RMSE against the RAW measured torque over all held-out samples,
so every candidate is judged on the same target: a cut-off that smooths away the arm's motion
loses what the raw torque still holds, one that lets noise into q̈ biases the fit. Validation
files are never seen. :func:`cv_scores` scores every prior weight of a cut-off at once (one
set-up and one eigen-decomposition per fold, :mod:`sysid.estimation.prior_path`).

Candidates (:data:`CUTOFF_CANDIDATES`, :data:`PRIOR_CANDIDATES`) are fixed lists. Scores within
:data:`TIE_TOLERANCE` of the smallest are ties the held-out data cannot break: of those,
:func:`choose` keeps the highest cut-off (the least smoothing, the shortest settling trimmed),
and at it the largest prior weight (the most regularised). Every score goes to params.json
(``fit.selection``) and stderr.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from sysid.errors import InputError, SolverError
from sysid.estimation.bounds import Bounds
from sysid.estimation.fit import FitOptions, qp_estimate, qp_estimates
from sysid.regressor.base import BaseParameters
from sysid.regressor.normal_equations import NormalEquations
from sysid.regressor.regressor import Regressor

__all__ = ["CUTOFF_CANDIDATES", "PRIOR_CANDIDATES", "TIE_TOLERANCE", "choose", "cv_score", "cv_scores",
           "cv_fold_ssr", "cv_joint_rmse", "pooled_rmse", "cutoff_candidates", "held_out_folds"]

#: Low-pass cut-offs tried by ``--cutoff auto`` [Hz] (those below 0.4 × the sample rate).
CUTOFF_CANDIDATES: tuple[float, ...] = (2.0, 3.0, 5.0, 8.0, 12.0, 20.0, 30.0, 40.0)
#: Relative prior weights tried by ``--prior auto`` (0: no prior).
PRIOR_CANDIDATES: tuple[float, ...] = (0.0, 1e-4, 1e-3, 1e-2, 1e-1, 1.0, 10.0)
#: Relative score difference below which two candidates tie. Which held-out samples score the
#: candidates moves their scores by about 5e-4 relative (a 300 s, 1 kHz ever6 log: 12 000 kept
#: samples spread over it against all 300 000), so a closer difference says nothing; so does the
#: low cut-offs' scoring at the kept rate (:mod:`sysid.estimation.kept_rate`): by at most 6e-6 on
#: synthetic 1 kHz ever6 logs, up to 1.1e-3 on the Kinova Gen3's real ones (current, 12 Hz). On the
#: Kinova logs the best candidate leads the next by 0.9 % (current) and 2.8 % (torque sensor).
TIE_TOLERANCE = 2e-3


def choose(table: dict[tuple, float | None], tolerance: float = TIE_TOLERANCE) -> tuple:
    """The (cut-off, prior) of ``table`` to fit with: among the scores within ``tolerance`` (relative)
    of the smallest, the highest cut-off, then its largest prior (a cut-off of None ranks lowest).

    Raises:
        InputError: no candidate has a score.
    """
    ok = {k: v for k, v in table.items() if v is not None}
    if not ok:
        raise InputError("no cross-validation candidate has a score")
    limit = min(ok.values()) * (1.0 + tolerance)
    tied = [k for k, v in ok.items() if v <= limit]
    top = max((c for c, _ in tied), key=lambda c: -math.inf if c is None else c)
    return top, max(w for c, w in tied if c == top)


def cutoff_candidates(dt: float) -> tuple[float, ...]:
    """The cut-offs of :data:`CUTOFF_CANDIDATES` a record sampled every dt [s] can take."""
    return tuple(c for c in CUTOFF_CANDIDATES if c < 0.4 / dt)


def cv_score(regressor: Regressor, parts: Sequence[NormalEquations], bounds: Bounds, options: FitOptions,
             base: BaseParameters) -> float:
    """Leave-one-block-out RMSE [N·m] against the raw torque of the held-out blocks.

    Raises:
        InputError: fewer than 2 blocks.
        SolverError: a fold's QP failed.
    """
    ssr = 0.0
    count = 0
    for held, phi in _fold_fits(regressor, parts, bounds, options, base):
        ssr += float(np.sum(held.ssr(phi, raw=True)))
        count += held.n_samples * regressor.n_joints
    if count == 0:
        raise InputError("every cross-validation fold has fewer equations than base parameters; record longer")
    return math.sqrt(ssr / count)


def cv_scores(regressor: Regressor, parts: Sequence[NormalEquations], bounds: Bounds, options: FitOptions,
              base: BaseParameters, priors: Sequence[float]) -> dict[float, float | None]:
    """:func:`cv_score` of every prior weight in ``priors``: weight -> RMSE [N·m] (None: a fold's QP failed).

    Each fold's training sum, scales and null-space projector are built once for all weights
    (:func:`sysid.estimation.fit.qp_estimates`); the scores are those :func:`cv_score` gives
    weight by weight (a test compares them).

    Raises:
        InputError: fewer than 2 blocks, or no fold with enough equations.
    """
    ssr = np.zeros(len(priors))
    failed = np.zeros(len(priors), dtype=bool)
    count = 0
    active: dict[int, np.ndarray] = {}  # each weight's active bounds, from one fold to the next
    for held, train in held_out_folds(regressor, parts, base):
        estimates = qp_estimates(regressor, train, bounds, options, base, priors, active)
        done = [k for k, phi in enumerate(estimates) if phi is not None]
        failed[[k for k in range(len(priors)) if estimates[k] is None]] = True
        if done:  # every weight's held-out residual in one product per joint
            ssr[done] += np.sum(held.ssr_many(np.stack([estimates[k] for k in done]), raw=True), axis=1)
        count += held.n_samples * regressor.n_joints
    if count == 0:
        raise InputError("every cross-validation fold has fewer equations than base parameters; record longer")
    return {float(w): None if failed[k] else math.sqrt(ssr[k] / count) for k, w in enumerate(priors)}


def cv_fold_ssr(regressor: Regressor, parts: Sequence[NormalEquations], bounds: Bounds, options: FitOptions,
                base: BaseParameters, prior: float) -> list[tuple[float, int]] | None:
    """:func:`cv_scores` of one prior weight, fold by fold: each held-out fold's residual sum of squares
    against the raw torque [N²·m²] and its number of equations (samples × joints); None: a fold's QP failed.

    ``pooled_rmse`` of the list is the weight's :func:`cv_scores` score (a test compares them).

    Raises:
        InputError: fewer than 2 blocks, or no fold with enough equations.
    """
    out: list[tuple[float, int]] = []
    options = replace(options, prior=float(prior), prior_metric="euclidean")  # the choice's scores are Euclidean
    for held, train in held_out_folds(regressor, parts, base):
        try:
            phi = qp_estimate(regressor, train, bounds, options, base)
        except SolverError:
            return None
        out.append((float(np.sum(held.ssr(phi, raw=True))), held.n_samples * regressor.n_joints))
    if not out or sum(n for _, n in out) == 0:
        raise InputError("every cross-validation fold has fewer equations than base parameters; record longer")
    return out


def pooled_rmse(folds: Sequence[tuple[float, int]]) -> float:
    """The RMSE [N·m] over every fold of (residual sum of squares [N²·m²], equations) pairs."""
    return math.sqrt(sum(s for s, _ in folds) / sum(n for _, n in folds))


def held_out_folds(regressor: Regressor, parts: Sequence[NormalEquations], base: BaseParameters):
    """Each held-out block with the sum of the others (folds too small to fit skipped)."""
    if len(parts) < 2:
        raise InputError("cross-validation needs at least 2 time blocks")
    for k, held in enumerate(parts):
        train = None
        for i, part in enumerate(parts):
            if i != k:
                train = part if train is None else train + part
        if train.n_samples * regressor.n_joints <= base.rank:
            continue
        yield held, train


def _fold_fits(regressor: Regressor, parts: Sequence[NormalEquations], bounds: Bounds, options: FitOptions,
               base: BaseParameters):
    """Each held-out block with the parameters fitted on the others (folds too small to fit skipped)."""
    for held, train in held_out_folds(regressor, parts, base):
        yield held, qp_estimate(regressor, train, bounds, options, base)


def cv_joint_rmse(regressor: Regressor, parts: Sequence[NormalEquations], bounds: Bounds, options: FitOptions,
                  base: BaseParameters) -> np.ndarray:
    """:func:`cv_score` joint by joint: (n,) leave-one-block-out RMSE [N·m] of each joint's raw torque.

    Raises:
        InputError: fewer than 2 blocks, or no fold with enough equations.
        SolverError: a fold's QP failed.
    """
    ssr = np.zeros(regressor.n_joints)
    count = 0
    for held, phi in _fold_fits(regressor, parts, bounds, options, base):
        ssr += held.ssr(phi, raw=True)
        count += held.n_samples
    if count == 0:
        raise InputError("every cross-validation fold has fewer equations than base parameters; record longer")
    return np.sqrt(ssr / count)
