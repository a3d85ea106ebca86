"""The cut-off and prior of ``sysid fit`` chosen by cross-validation on the training data.

Every (cut-off, prior) candidate is scored on the same kept samples of the training files
(:mod:`sysid.estimation.cv_subset`: the whole file, or segments spread over a long one; the
longest candidate's settling trimmed), each cut-off in one pass over the decoded copy of each
file (:class:`sysid.estimation.raw_store.RawStore`), the cut-offs in forked workers when there are
cores to spare; :func:`sysid.estimation.select.choose` picks the pair. Where the entropic prior
is used (:func:`sysid.estimation.entropic_choice.entropic_gate`: ``--prior-metric entropic``, or
training data with one-way joints), its (cut-off, weight) pairs are scored in the same passes on
the same samples (:func:`sysid.estimation.entropic_choice.entropic_scores`) and chosen by the same
rule instead. The fit that follows is the pass an explicit fit of that pair makes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

from sysid.errors import SolverError
from sysid.estimation import cv_subset
from sysid.estimation.cv_subset import file_budgets, plan_segments, segment_parts, segment_span
from sysid.estimation.kept_rate import scoring_step
from sysid.estimation.friction_select import is_auto
from sysid.estimation.passes import FoldGroups, Passes, cv_chunk
from sysid.estimation.select import PRIOR_CANDIDATES, TIE_TOLERANCE, choose, cutoff_candidates, cv_scores
from sysid.progress import say_finding
from sysid.regressor.normal_equations import POOLED, summed
from sysid.regressor.regressor import Regressor

__all__ = ["Choice", "choose_options", "cv_folds", "scoring_plans", "selection_table"]


@dataclass
class Choice:
    """What the cross-validation chose: cut-off (None: the settings'), prior, the record of it,
    every Euclidean (cut-off, prior) score, whether those scores decided, the chosen cut-off's
    folds (for ``--friction auto``, else empty), the prior's metric, and the Euclidean weight the
    delay search scores with (the prior, unless the entropic prior was chosen)."""

    cutoff: float | None
    prior: float
    selection: dict
    table: dict
    scoring: bool
    folds: list
    metric: str = "euclidean"
    delay_prior: float | None = None

    @classmethod
    def given(cls, prior: float) -> Choice:
        """What a fit given its cut-off and prior weight ``prior`` records: nothing chosen."""
        return cls(None, prior, {"folds": 0, "cutoff_hz": None, "prior": prior, "reason": "cut-off and prior given"},
                   {}, False, [])


def _candidates(settings, passes: Passes, files: list[Path], stores: list) -> tuple[tuple, float | None]:
    """The cut-off candidates every file can take (empty: the settings' cut-off) and the common trim [s]."""
    if settings.cutoff_hz != "auto":
        return (), None
    sizes = [(passes.dts[path], store.n_samples) for path, store in zip(files, stores)]
    candidates = tuple(c for c in cutoff_candidates(min(dt for dt, _ in sizes))
                       if all(4 * settings.preprocessing(dt, c).trim_samples(dt) <= n for dt, n in sizes))
    if not candidates or settings.trim_s is not None:
        return candidates, None
    # every candidate is scored on the same samples: the longest settling
    return candidates, max(settings.preprocessing(dt, c).trim_samples(dt) * dt for dt, _ in sizes for c in candidates)


def choose_options(regressor: Regressor, view, bounds, base, files: list[Path], stores: list, settings,
                   passes: Passes, workers: int, one_way: frozenset[str] = frozenset(), spare=None) -> Choice:
    """Score every (cut-off, prior) candidate on the scoring subset (:mod:`sysid.estimation.cv_subset`);
    ``one_way``: the identified joints moving one way only in the training data (the entropic gate);
    ``spare``: a :class:`sysid.threads.Spare` the candidates' worker is kept for (when one is forked)."""
    from sysid.estimation.entropic_choice import entropic_gate, entropic_scores

    candidates, common_trim = _candidates(settings, passes, files, stores)
    auto_cutoff = bool(candidates)  # too short to compare cut-offs: the rate's fixed default (params.json says so)
    fixed_prior = 0.0 if settings.prior == "auto" else float(settings.prior)
    # scored with the Euclidean prior (one eigen-decomposition per fold for every weight); where the
    # entropic gate opens, its (cut-off, weight) pairs are scored in the same passes as well
    cv_options = replace(settings.options, prior=fixed_prior, weighting="none", prior_metric="euclidean")
    priors = PRIOR_CANDIDATES if settings.prior == "auto" else (fixed_prior,)
    cutoffs = candidates or (None,)
    pairs = [(c, w) for c in cutoffs for w in priors]
    plans, trims = scoring_plans(files, stores, passes, cutoffs[0], common_trim)
    keep_parts = is_auto(settings.friction)  # only --friction auto uses the chosen cut-off's folds
    entropic, why = entropic_gate(settings.prior_metric, settings.prior, one_way)

    def blocks_of(c) -> list:
        parts_by_file = []
        for path, store, plan in zip(files, stores, plans):
            spec, dt = passes.spec(path, c, common_trim), passes.dts[path]
            if plan is None:  # the whole file, in CV_BLOCKS time blocks cut from the fit's own windows
                parts = FoldGroups()
                passes.normal_equations(path, c, store=store, trim_s=common_trim, parts=parts, report=False, scoring=True, pool=False,
                                        part_size=cv_chunk(store.n_samples, spec, dt) if settings.chunk is None
                                        else None)
            else:  # CV_BLOCKS segments spread over the whole file
                parts = segment_parts(passes.accumulated, store, spec, dt, plan, spec.trim_samples(dt),
                                      pooled=not keep_parts)
            parts_by_file.append(parts)
        return parts_by_file

    def folds_of(parts_by_file: list) -> list:
        folds = cv_folds(parts_by_file)
        # scored in total only unless --friction auto needs them: the sums over all joints (1/n of the work per fold)
        return folds if keep_parts else [_pooled(f) for f in folds]

    def candidate(c) -> tuple[dict, list, int, dict, int]:
        parts_by_file = blocks_of(c)
        folds = folds_of(parts_by_file)
        scores = (cv_scores(regressor, [view(f) for f in folds], bounds, cv_options, base, priors)
                  if len(folds) >= 2 and len(pairs) > 1 else {})
        geometric = (entropic_scores(regressor, [[view(_pooled(p)) for p in ps] for ps in parts_by_file], bounds,
                                     settings.options, base) if entropic else {})
        return scores, folds if keep_parts else [], len(folds), geometric, sum(len(ps) for ps in parts_by_file)

    costs = [_pass_cost(files, stores, plans, passes, c, common_trim) for c in cutoffs]
    table, geometric, kept, n_folds, n_blocks = _scored(candidate, cutoffs, workers, passes, spare, costs)
    scored = sum(s.n_samples - 2 * t if p is None else sum(b - a for a, b in p)
                 for s, t, p in zip(stores, trims, plans))
    how = {"common_trim_s": common_trim, "scored_samples": int(scored),
           "segments": [None if p is None else [list(ab) for ab in p] for p in plans]}
    if entropic and any(v is not None for v in geometric.values()):
        choice = _entropic_choice(geometric, table, auto_cutoff, how, why, len(files), n_blocks, passes.progress)
        if keep_parts:  # --friction auto: the chosen cut-off's folds
            choice.folds = kept["folds"] if choice.selection["cutoff_hz"] == kept["cutoff"] else \
                folds_of(blocks_of(choice.selection["cutoff_hz"]))
        return choice
    if not (n_folds >= 2 and len(pairs) > 1):
        cutoff, prior = pairs[0]
        return Choice(cutoff, prior, {"folds": n_folds, "cutoff_hz": cutoff, "prior": prior, **how,
                                       "reason": "too few files or samples for cross-validation: the first candidate"},
                       table, False, kept["folds"], "entropic" if entropic else "euclidean", prior)
    ok = {k: v for k, v in table.items() if v is not None}
    if not ok:
        raise SolverError("--cutoff/--prior auto: every candidate's fit failed; give values")
    cutoff, prior = choose(table)
    if keep_parts and cutoff != kept["cutoff"]:  # --friction auto: the chosen cut-off's folds
        kept["folds"] = candidate(cutoff)[1]
    labels = {f"{c:g} Hz, prior {w:g}" if c is not None else f"prior {w:g}": table[(c, w)] for c, w in pairs}
    kind = "files" if len(files) >= 2 else ("time blocks" if plans[0] is None else "segments spread over the log")
    best, smallest = ok[(cutoff, prior)], min(ok.values())
    selection = {"folds": n_folds, "fold_kind": kind, "scores_rmse_Nm": labels, "cutoff_hz": cutoff, "prior": prior,
                 "tie_tolerance": TIE_TOLERANCE, **how,
                 "reason": f"cross-validated RMSE {best:.4g} N·m over {n_folds} held-out {kind} of the training data: "
                           f"the highest cut-off, then the largest prior, within {100 * TIE_TOLERANCE:g} % of the "
                           f"smallest ({smallest:.4g} N·m)"}
    say_finding(f"preprocessing and prior chosen by cross-validation over {n_folds} held-out {kind}:\n"
                + selection_table(table, (cutoff, prior)), passes.progress)
    return Choice(cutoff if auto_cutoff else None, prior, selection, table, True, kept["folds"],
                  "entropic" if entropic else "euclidean", prior)


def _pass_cost(files: list[Path], stores: list, plans: list, passes: Passes, cutoff: float | None,
               trim_s: float | None) -> float:
    """A candidate's scoring passes' cost, in samples: those their windows hold, counted twice where
    the regressor is filtered at the log's rate (measured: 4.7 against 2.3 µs per sample on a 12 s,
    1 kHz, 12-joint log); what orders the candidates over workers."""
    total = 0.0
    for path, store, plan in zip(files, stores, plans):
        spec, dt = passes.spec(path, cutoff, trim_s), passes.dts[path]
        samples = store.n_samples if plan is None else segment_span(store.n_samples, spec, dt, plan)
        total += samples * (2.0 if scoring_step(spec, dt) == 1 else 1.0)
    return total


def _scored(candidate, cutoffs: tuple, workers: int, passes: Passes, spare=None,
            costs: list[float] | None = None) -> tuple[dict, dict, dict, int, int]:
    """Every cut-off's ``candidate`` results gathered: the Euclidean (cut-off, prior) scores, the
    entropic ones, the best cut-off's folds (``kept``: cut-off and folds), the folds and time blocks
    counted.

    The candidates are independent passes: with ``workers`` > 1, spread over forked workers (the
    regressor prepared first, so that they inherit it), each returning its scores (and folds under
    ``--friction auto``); the same numbers as one after the other. The workers take the costliest
    first (``costs``, :func:`_pass_cost`), so that the last ones taken are short and the workers end
    together. A worker is kept for ``spare``.
    """
    from sysid.threads import fork_map

    go_parallel = workers > 1 and len(cutoffs) > 1 and passes.executor is None
    if go_parallel:
        passes.accumulated.prepare()
        order = sorted(range(len(cutoffs)), key=lambda k: -costs[k]) if costs else list(range(len(cutoffs)))
        done = fork_map(candidate, [cutoffs[k] for k in order], workers, in_child=passes.quiet.set, spare=spare)
        results = [done[order.index(k)] for k in range(len(cutoffs))]
    else:
        results = (candidate(c) for c in cutoffs)
    table: dict[tuple, float | None] = {}
    geometric: dict[tuple, float | None] = {}
    kept: dict = {}
    n_folds = n_blocks = 0
    for c, (scores, folds, n_folds, geo, n_blocks) in zip(cutoffs, results):
        table.update({(c, w): v for w, v in scores.items()})
        geometric.update({(c, w): v for w, v in geo.items()})
        if not kept or _best_of(table, c) < _best_of(table, kept["cutoff"]):
            kept.update(cutoff=c, folds=folds)
    return table, geometric, kept, n_folds, n_blocks


def _entropic_choice(geometric: dict, table: dict, auto_cutoff: bool, how: dict, why: str, n_files: int,
                     n_blocks: int, progress) -> Choice:
    """The entropic prior's (cut-off, weight) of the scores ``geometric``
    (:func:`sysid.estimation.entropic_choice.choose_entropic`), recorded; the delay search scores with
    the Euclidean table's best weight at that cut-off."""
    from sysid.estimation.entropic_choice import choose_entropic

    cutoff, prior = choose_entropic(geometric)
    ok = {k: v for k, v in geometric.items() if v is not None}
    best, smallest = ok[(cutoff, prior)], min(ok.values())
    kinds = (f"{n_files} held-out files and " if n_files >= 2 else "") + f"{n_blocks} held-out time blocks"

    def labels(scores: dict) -> dict:
        return {f"{c:g} Hz, prior {w:g}" if c is not None else f"prior {w:g}": v for (c, w), v in scores.items()}

    selection = {"folds": (n_files if n_files >= 2 else 0) + n_blocks,
                 "fold_kind": "files and time blocks" if n_files >= 2 else "time blocks",
                 "prior_metric": "entropic", "gate": why, "scores_relative": labels(geometric),
                 "euclidean_scores_rmse_Nm": labels(table), "cutoff_hz": cutoff,
                 "prior": prior, "tie_tolerance": TIE_TOLERANCE, **how,
                 "reason": f"relative RMS error {best:.4g} over {kinds} (the mean of each kind's mean relative "
                           f"squared error) with the entropic prior: the largest prior, then the highest cut-off, "
                           f"within {100 * TIE_TOLERANCE:g} % of the smallest ({smallest:.4g})"}
    say_finding(f"entropic prior ({why}); cut-off and weight chosen by cross-validation over {kinds}:\n"
                + selection_table(geometric, (cutoff, prior), score="CV rel. error"), progress)
    euclid = sorted((v, w) for (c, w), v in table.items() if c == cutoff and v is not None)
    return Choice(cutoff if auto_cutoff else None, prior, selection, table, False, [], "entropic",
                  euclid[0][1] if euclid else None)


def selection_table(scores: dict[tuple[float | None, float], float | None], chosen: tuple[float | None, float],
                    rows: int = 6, score: str = "CV RMSE [N·m]") -> str:
    """The best candidates of a cross-validated choice as a small aligned table, the chosen one marked.

    Args:
        scores: (cut-off [Hz] or None, prior weight) -> cross-validated torque RMSE [N·m] (None: failed).
        chosen: the (cut-off, prior) pair kept.
        rows: how many candidates to list, best first (the chosen one is always listed).
        score: the score column's heading.
    """
    ranked = sorted(((k, v) for k, v in scores.items() if v is not None), key=lambda kv: kv[1])
    shown = ranked[:rows] + [kv for kv in ranked[rows:] if kv[0] == chosen]
    lines = [f"  {'cut-off [Hz]':>12} {'prior':>10} {score:>14}"]
    for (c, w), v in shown:
        cut = "-" if c is None else f"{c:g}"
        lines.append(f"  {cut:>12} {w:>10.4g} {v:>14.4g}" + ("  <- chosen" if (c, w) == chosen else ""))
    return "\n".join(lines)


def scoring_plans(files: list[Path], stores: list, passes: Passes, cutoff: float | None,
                  trim_s: float | None = None) -> tuple[list, list[int]]:
    """The samples the candidates are scored on (:mod:`sysid.estimation.cv_subset`): per file None
    (scored whole) or its spread segments, and each file's trim [samples] at ``cutoff`` (with the
    common trim ``trim_s`` [s] when given)."""
    specs = [passes.spec(path, cutoff, trim_s) for path in files]
    trims = [spec.trim_samples(passes.dts[path]) for spec, path in zip(specs, files)]
    shares = file_budgets([store.n_samples - 2 * trim for store, trim in zip(stores, trims)], cv_subset.SCORE_SAMPLES)
    plans = [None if share is None else plan_segments(store.n_samples, trim, spec.decimate, share)
             for share, store, trim, spec in zip(shares, stores, trims, specs)]
    return plans, trims


def cv_folds(parts_by_file: list[list]) -> list:
    """Whole files are the folds when there are several (different trajectories: the honest test of
    what the fit must do, predict motion it was not fitted on), else the one file's time blocks."""
    if len(parts_by_file) >= 2:
        return [summed(ps) for ps in parts_by_file]
    return list(parts_by_file[0])


def _pooled(ne):
    """``ne``'s sums over all joints (itself when they are those already)."""
    return ne if ne.joints == (POOLED,) else ne.pooled()


def _best_of(table: dict, cutoff) -> float:
    """The smallest score of ``cutoff`` over its priors (inf when none succeeded or none scored)."""
    scores = [v for (c, _), v in table.items() if c == cutoff and v is not None]
    return min(scores, default=math.inf)
