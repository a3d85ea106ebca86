"""The entropic prior under ``--prior auto``: when it is used, and its cut-off and weight chosen together.

**When.** ``--prior-metric auto`` (the default) keeps the Euclidean prior and its fast
cross-validation (:mod:`sysid.estimation.option_choice`) unless the training data move some
identified joint in one direction only (:func:`sysid.estimation.diagnostics.one_way_joints`).
Such data cannot separate that joint's Coulomb friction from its offset and gravity, and they
sample only one side of each motion the fit must later predict: many directions are then left
to the prior, so the prior's shape decides them, and the frame-invariant entropic divergence of
Lee, Wensing & Park (:mod:`sysid.estimation.entropic`) is the one whose shape follows each
link's own geometry. Data that move every joint both ways (the simulated and bench excitations)
keep the Euclidean path unchanged. ``--prior-metric entropic`` uses this rule on any data;
``--prior-metric euclidean`` never does.

**How.** Every (cut-off, weight) pair of the cut-off candidates and :data:`ENTROPIC_CANDIDATES`
is scored on the training data with two kinds of folds at once, on the same kept samples the
Euclidean choice scores: the training files (each held out in turn, the others fitted: a
trajectory the fit has not seen) and the time blocks of every file (each block held out, all
the others fitted: more, shorter folds). Each held-out fold's error is its relative squared
error against the raw measured torque, ``‖τ̂ − τ‖² / ‖τ‖²`` summed over the joints, so every
fold counts alike whatever its torque scale; a kind's score is the mean over its folds, and
the pair's score is the root of the mean over the kinds (one kind when the other has fewer
than two folds). :func:`choose_entropic` picks the pair: of the scores within
:data:`sysid.estimation.select.TIE_TOLERANCE` of the smallest, the largest weight, then the
highest cut-off at it. The Euclidean rule breaks ties the other way round (cut-off first); here
the data leave directions to the prior, and of candidates they cannot tell apart the more
regularised one is kept: on the one 2 s Kinova run of the tutorial, 8 Hz with weight 0.1 ties
with 20 Hz and 1e-3 (0.03 % apart), and the latter puts one link's mass at 9× its nominal.

Why this score (measured on the Kinova Gen3 logs of ``shared/real``, held-out error on the two
validation runs: no fit's choice sees them, but the rules were compared on them, so this one was
picked with them in view; every rule tried is in docs/methods.md): the pooled RMSE in
N·m that the Euclidean choice uses is dominated by the folds of largest torque or error (one
block of one torque-sensor file has up to 13 times the median block's relative error); the files
alone or the blocks alone miss on one kind of log (17.2 % sensor / 37.7 % current, 14.7 % /
41.7 %); both kinds together give 13.5 % (8 Hz, weight 1) and 27.9 % (12 Hz, weight 0.1) against
grid bests of 12.4 % and 27.4 %. On the current logs the best pairs score within 0.3 % of each
other: the choice there is close. On the seven one-joint runs that took no part in the comparison
(``python -m tests.kinova_trapez``) the rule is better too: 14.4 / 9.4 / 35.3 % against the
Euclidean 24.9 / 20.8 / 55.8 % on the three whose torque sensors carry a load, 57.9 % against
60.8 % on the mean of the seven current runs.

Cost: one Newton fit (:func:`sysid.estimation.entropic.solve_entropic`) per fold, weight and
cut-off, about 100 times the Euclidean choice (whose weights share one eigen-decomposition
per fold): tens of seconds on the Kinova logs, paid only where the gate opens.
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
from sysid.regressor.normal_equations import NormalEquations, summed
from sysid.regressor.regressor import Regressor

__all__ = ["ENTROPIC_CANDIDATES", "METRICS", "choose_entropic", "entropic_gate", "entropic_scores", "fold_kinds"]

#: Relative weights of the entropic prior tried by ``--prior auto`` (the Euclidean list without 0:
#: the entropic fit needs a weight > 0, and a weight of 1e-4 already leaves the links to the data).
ENTROPIC_CANDIDATES: tuple[float, ...] = (1e-4, 1e-3, 1e-2, 1e-1, 1.0, 10.0)
#: Values of ``--prior-metric``.
METRICS: tuple[str, ...] = ("auto", "euclidean", "entropic")


def entropic_gate(metric: str, prior: float | str, one_way: set[str] | frozenset[str]) -> tuple[bool, str]:
    """Whether ``--prior auto`` chooses the entropic prior's cut-off and weight, and why.

    Args:
        metric: ``--prior-metric`` (one of :data:`METRICS`).
        prior: ``--prior`` (``"auto"`` or a weight: a given weight is never chosen).
        one_way: the identified joints that move one way only in the training data.

    Returns:
        (used, reason for params.json).
    """
    if prior != "auto" or metric == "euclidean":
        return False, "Euclidean prior" + (" (given)" if metric == "euclidean" else "")
    if metric == "entropic":
        return True, "--prior-metric entropic"
    if one_way:
        return True, (f"{', '.join(sorted(one_way))} move one way only in the training data: the prior decides "
                      "what they leave open")
    return False, "every joint moves both ways in the training data: the Euclidean prior"


def fold_kinds(parts_by_file: Sequence[Sequence[NormalEquations]]) -> dict[str, list[NormalEquations]]:
    """The two kinds of folds of :func:`entropic_scores`: ``files`` (each file's parts summed, when
    there are at least two files) and ``blocks`` (every part of every file, when at least two)."""
    kinds: dict[str, list[NormalEquations]] = {}
    if len(parts_by_file) >= 2:
        kinds["files"] = [summed(parts) for parts in parts_by_file]
    blocks = [p for parts in parts_by_file for p in parts]
    if len(blocks) >= 2:
        kinds["blocks"] = blocks
    return kinds


def _kind_errors(regressor: Regressor, folds: Sequence[NormalEquations], bounds: Bounds, options: FitOptions,
                 base: BaseParameters, candidates: Sequence[float]) -> list[float | None]:
    """Per weight, the mean over held-out folds of the relative squared error (None: a fold's fit failed)."""
    sums = np.zeros(len(candidates))
    failed = np.zeros(len(candidates), dtype=bool)
    count = 0
    for held, train in held_out_folds(regressor, folds, base):  # folds too small to fit skipped
        energy = float(np.sum(held.ttt_raw))
        if energy <= 0.0:
            continue
        count += 1
        for j, weight in enumerate(candidates):
            if failed[j]:
                continue
            try:
                phi = qp_estimate(regressor, train, bounds, replace(options, prior=float(weight)), base)
            except SolverError:
                failed[j] = True
                continue
            sums[j] += float(np.sum(held.ssr(phi, raw=True))) / energy
    if count < 2:
        return [None] * len(candidates)
    return [None if failed[j] else float(sums[j] / count) for j in range(len(candidates))]


def entropic_scores(regressor: Regressor, parts_by_file: Sequence[Sequence[NormalEquations]], bounds: Bounds,
                    options: FitOptions, base: BaseParameters,
                    candidates: Sequence[float] = ENTROPIC_CANDIDATES) -> dict[float, float | None]:
    """Every candidate weight's score at one cut-off: the root of the mean over the fold kinds
    (:func:`fold_kinds`) of the mean held-out relative squared error of the raw torque.

    Args:
        parts_by_file: each training file's parts at this cut-off (any joints' rows: pooled sums suffice).
        options: the fit's options (the metric is set to entropic, weighting to none).

    Returns:
        weight -> relative RMS error (dimensionless), None where a fold's fit failed; empty when
        no kind has two folds with enough equations.
    """
    options = replace(options, prior_metric="entropic", weighting="none")
    per_kind = [_kind_errors(regressor, folds, bounds, options, base, candidates)
                for folds in fold_kinds(parts_by_file).values()]
    per_kind = [errs for errs in per_kind if any(e is not None for e in errs)]
    if not per_kind:
        return {}
    out: dict[float, float | None] = {}
    for j, weight in enumerate(candidates):
        errs = [kind[j] for kind in per_kind]
        out[float(weight)] = None if any(e is None for e in errs) else math.sqrt(sum(errs) / len(errs))  # type: ignore[arg-type]
    return out


def choose_entropic(table: dict[tuple, float | None], tolerance: float = TIE_TOLERANCE) -> tuple:
    """The (cut-off, weight) of ``table`` to fit with: among the scores within ``tolerance`` (relative)
    of the smallest, the largest weight, then the highest cut-off at it (a cut-off of None ranks lowest).

    Raises:
        InputError: no candidate has a score.
    """
    ok = {k: v for k, v in table.items() if v is not None}
    if not ok:
        raise InputError("no cross-validation candidate of the entropic prior has a score")
    limit = min(ok.values()) * (1.0 + tolerance)
    tied = [k for k, v in ok.items() if v <= limit]
    weight = max(w for _, w in tied)
    return max((c for c, w in tied if w == weight), key=lambda c: -math.inf if c is None else c), weight
