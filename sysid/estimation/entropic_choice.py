"""The entropic prior's weight under ``--prior auto``: leave-one-block-out cross-validation.

``sysid fit --prior-metric entropic --prior auto`` first chooses the cut-off as the Euclidean
prior does (:mod:`sysid.estimation.option_choice`: every (cut-off, weight) pair scored with the
Euclidean prior, whose weights share one eigen-decomposition per fold), then the entropic
weight at that cut-off from :data:`ENTROPIC_CANDIDATES`. The folds are every time block of every
training file (:data:`sysid.estimation.cv_subset.CV_BLOCKS` per file), not the files alone:
each block in turn is held out, the others fitted with the entropic prior (Newton's method,
:mod:`sysid.estimation.entropic`; no LMI step is needed), and the held-out raw torque predicted.
The score is the RMSE over all held-out samples; scores within
:data:`sysid.estimation.select.TIE_TOLERANCE` of the smallest tie, and of those the largest
weight is kept (the most regularised), as for the Euclidean weight.

Why this rule and not the evidence (:mod:`sysid.estimation.evidence`), measured on the Kinova
Gen3 logs (2026-12-21; ``sysid fit`` defaults but ``--prior-metric entropic``, the cut-off rule
picks 20 Hz for both; held-out error on the two validation runs, which no rule sees): this rule
gives 22.9 % (torque sensors, weight 1e-4) and 32.5 % (current, 1e-2); the evidence, at the same
cut-off, 23.5 % and 38.3 % (``python -m tests.kinova_priors sensor|current``): it settles at
weights of 3e-6 and 2e-5, trusting the data too much, because the residual is model error and
coloured, not the white noise its likelihood assumes. The evidence is kept for a log too short
to cut into two blocks.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from sysid.errors import InputError, SolverError
from sysid.estimation.bounds import Bounds
from sysid.estimation.fit import FitOptions, qp_estimate
from sysid.estimation.select import TIE_TOLERANCE, held_out_folds
from sysid.regressor.base import BaseParameters
from sysid.regressor.normal_equations import NormalEquations
from sysid.regressor.regressor import Regressor

__all__ = ["ENTROPIC_CANDIDATES", "entropic_cv"]

#: Relative weights of the entropic prior tried by ``--prior auto`` (the Euclidean list without 0:
#: the entropic fit needs a weight > 0, and a weight of 1e-4 already leaves the links to the data).
ENTROPIC_CANDIDATES: tuple[float, ...] = (1e-4, 1e-3, 1e-2, 1e-1, 1.0, 10.0)


def entropic_cv(regressor: Regressor, blocks: Sequence[NormalEquations], bounds: Bounds, options: FitOptions,
                base: BaseParameters, candidates: Sequence[float] = ENTROPIC_CANDIDATES) -> tuple[float, dict]:
    """The entropic weight of ``candidates`` with the smallest leave-one-block-out RMSE (ties: the largest).

    Args:
        blocks: the training data's time blocks (any joints' rows: pooled sums are enough).
        options: the fit's options (the metric is set to entropic, weighting to none).

    Returns:
        The weight, and the record for params.json (rule, folds, every weight's score [N·m]).

    Raises:
        InputError: fewer than 2 blocks with enough equations.
        SolverError: every candidate's fit failed on some fold.
    """
    if len(blocks) < 2:
        raise InputError("the entropic prior's weight needs at least 2 time blocks of training data; give --prior")
    options = replace(options, prior_metric="entropic", weighting="none")
    ssr = np.zeros(len(candidates))
    failed = np.zeros(len(candidates), dtype=bool)
    count, folds = 0, 0
    for held, train in held_out_folds(regressor, blocks, base):  # folds too small to fit skipped
        folds += 1
        for j, weight in enumerate(candidates):
            if failed[j]:
                continue
            try:
                phi = qp_estimate(regressor, train, bounds, replace(options, prior=float(weight)), base)
            except SolverError:
                failed[j] = True
                continue
            ssr[j] += float(np.sum(held.ssr(phi, raw=True)))
        count += held.n_samples * regressor.n_joints
    if folds < 2 or count == 0:
        raise InputError("the entropic prior's weight: fewer than 2 time blocks hold enough equations; give --prior")
    scores = {float(w): None if failed[j] else math.sqrt(ssr[j] / count) for j, w in enumerate(candidates)}
    ok = {w: v for w, v in scores.items() if v is not None}
    if not ok:
        raise SolverError("--prior-metric entropic --prior auto: every candidate weight's fit failed; give --prior")
    limit = min(ok.values()) * (1.0 + TIE_TOLERANCE)
    weight = max(w for w, v in ok.items() if v <= limit)
    return weight, {"rule": "leave-one-block-out cross-validation at the chosen cut-off", "folds": folds,
                    "scores_rmse_Nm": {f"{w:g}": v for w, v in scores.items()}, "weight": weight}
