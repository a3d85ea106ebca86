"""`sysid fit` end to end: datasets in, verified parameters and params.json out."""

from __future__ import annotations

import contextlib
import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from sysid.errors import InputError, SolverError
from sysid.estimation import cv_subset
from sysid.estimation.cv_subset import CV_BLOCKS, file_budgets, plan_segments, segment_parts
from sysid.estimation.bounds import apply_bounds_file, default_bounds, parse_fraction, physical_bounds
from sysid.estimation.diagnostics import LogStats, diagnose, one_way_joints
from sysid.estimation.fit import FitOptions, FitResult, fit_normal_equations, metrics_of
from sysid.estimation.passes import BLOCK_SAMPLES, FoldGroups, Passes, cv_chunk, sha256_of
from sysid.estimation.select import PRIOR_CANDIDATES, TIE_TOLERANCE, choose, cutoff_candidates, cv_scores
from sysid.heap import reuse_freed_arrays
from sysid.model.robot import RobotSpec
from sysid.estimation.friction_select import FRICTION_CANDIDATES, auto_extras, auto_friction, is_auto, wide_model
from sysid.regressor.friction import DEFAULT_STRIBECK_VELOCITY, DEFAULT_TERMS, FrictionModel
from sysid.regressor.normal_equations import NormalEquations
from sysid.regressor.regressor import Regressor
from sysid.signals.filtering import Preprocessing

__all__ = ["FitSettings", "identify", "expand_inputs", "sha256_of", "BLOCK_SAMPLES", "CV_BLOCKS"]

#: Next-best prior weights tried when the cross-validated one's fit fails (see ``_fit_with_fallbacks``).
MAX_PRIOR_FALLBACKS = 2


@dataclass(frozen=True)
class FitSettings:
    """Everything ``sysid fit`` lets a user choose.

    Attributes:
        options: estimation settings (solver, weighting, consistency, regularisation); the
            default is physically consistent links (``consistency="lmi"``).
        bounds: ``"none"`` (default: friction and armature >= 0, nothing else boxed),
            ``"30%"``-style fraction around nominal, or a path to a bounds file (YAML/JSON)
            applied over the ``none`` default.
        prior: ``"auto"`` (default: the weight of the prior toward nominal chosen by
            cross-validation over time blocks of the training data) or a weight >= 0.
        friction: per-joint terms; a tuple of terms for every joint, or a dict joint -> terms; a
            tuple holding ``"auto"`` chooses each joint's set by cross-validation
            (:mod:`sysid.estimation.friction_select`; other terms in it, e.g. Ia, go into every set).
        stribeck_velocity: Stribeck velocity of the ``fs`` term [rad/s].
        cutoff_hz: ``"auto"`` (default: chosen by cross-validation, :mod:`sysid.estimation.select`),
            a frequency [Hz], or None (the rate's fixed default, :meth:`Preprocessing.default_for`).
        order, decimate, velocity, torque, trim_s: preprocessing overrides (None keeps the
            default for the dataset's rate).
        chunk: kept samples per processing window (None: sized for ~40 MB of regressor);
            workers: processes (with ``scheduler="local"``: the local Dask cluster's).
        scheduler: None (this machine, ``workers`` processes), ``"local"`` (a Dask
            LocalCluster) or a Dask scheduler address (``tcp://host:8786``): where the
            windows are accumulated (:mod:`sysid.estimation.distributed`, the ``[dask]`` extra).
        source: what reads the inputs: None reads dataset MCAP files only; a
            :class:`sysid.acquisition.import_source.LogSource` also takes CSV logs and ROS 2
            bags directly (``chunks(path, n)`` and ``describe(path)``).
    """

    options: FitOptions = FitOptions(consistency="lmi")
    bounds: str = "none"
    friction: tuple[str, ...] | dict[str, tuple[str, ...]] = DEFAULT_TERMS
    cutoff_hz: float | str | None = "auto"
    prior: float | str = "auto"
    stribeck_velocity: float = DEFAULT_STRIBECK_VELOCITY
    order: int | None = None
    decimate: int | None = None
    velocity: str | None = None
    torque: str | None = None
    trim_s: float | None = None
    chunk: int | None = None
    workers: int = 1
    scheduler: str | None = None
    source: object | None = None

    def __post_init__(self) -> None:
        if isinstance(self.cutoff_hz, str) and self.cutoff_hz != "auto":
            raise InputError(f"--cutoff must be auto or a frequency in Hz, got {self.cutoff_hz!r}")
        if isinstance(self.prior, str) and self.prior != "auto":
            raise InputError(f"--prior must be auto, 0 or a weight, got {self.prior!r}")
        if not isinstance(self.prior, str) and not (self.prior >= 0 and math.isfinite(self.prior)):
            raise InputError(f"--prior must be auto or a weight >= 0, got {self.prior!r}")

    def preprocessing(self, dt: float, cutoff_hz: float | None = None) -> Preprocessing:
        """The preprocessing for data sampled every dt [s] (with ``cutoff_hz`` when given)."""
        spec = Preprocessing.default_for(dt)
        cutoff = cutoff_hz if cutoff_hz is not None else (None if self.cutoff_hz == "auto" else self.cutoff_hz)
        overrides = {k: v for k, v in (("cutoff_hz", cutoff), ("order", self.order),
                                       ("decimate", self.decimate), ("velocity", self.velocity),
                                       ("torque", self.torque), ("trim_s", self.trim_s)) if v is not None}
        spec = replace(spec, **overrides)
        spec.check_rate(dt)
        return spec


def expand_inputs(paths: Sequence[str | Path]) -> list[Path]:
    """Files as given (datasets, or logs a :class:`~sysid.acquisition.import_source.LogSource` reads),
    directories expanded to their ``*.mcap`` files (sorted).

    Raises:
        InputError: a path does not exist or a directory holds no MCAP file.
    """
    out: list[Path] = []
    for item in paths:
        path = Path(item)
        if path.is_dir():
            found = sorted(path.glob("*.mcap"))
            if not found:
                raise InputError(f"{path}: directory holds no .mcap file; give recordings made by sysid record/import")
            out.extend(found)
        elif path.is_file():
            out.append(path)
        else:
            raise InputError(f"{path}: dataset not found; give an .mcap file or a directory of them")
    return out


def _regressor(robot: RobotSpec, friction, stribeck_velocity: float = DEFAULT_STRIBECK_VELOCITY) -> Regressor:
    if is_auto(friction):  # the wide model, accumulated once; the fit's regressor is chosen later
        model = wide_model(robot.joints, auto_extras(friction), stribeck_velocity=stribeck_velocity)
    elif isinstance(friction, dict):
        model = FrictionModel.per_joint(robot.joints, friction, stribeck_velocity=stribeck_velocity)
    else:
        model = FrictionModel.uniform(robot.joints, friction, stribeck_velocity=stribeck_velocity)
    return Regressor(robot, model)


def identify(
    robot: RobotSpec,
    train: Sequence[str | Path],
    validate: Sequence[str | Path] = (),
    settings: FitSettings = FitSettings(),
    progress: Callable[[str, int, int], None] | None = None,
) -> tuple[FitResult, dict]:
    """Fit the robot's parameters on recordings and evaluate them on others.

    Args:
        robot: the robot whose identified joints are fitted.
        train: MCAP files or directories to fit on.
        validate: MCAP files or directories to evaluate the fit on.
        settings: the user's choices.
        progress: called with (label, done, total) as windows are processed.

    Returns:
        The fit, and the extra ``fit`` block of params.json (preprocessing, inputs, validation).
    """
    regressor = _regressor(robot, settings.friction, settings.stribeck_velocity)
    train_files = expand_inputs(train)
    validate_files = expand_inputs(validate) if validate else []
    if not train_files:
        raise InputError("no training dataset given; pass at least one .mcap file")

    with contextlib.ExitStack() as stack:
        executor = None
        if settings.scheduler is not None:
            from sysid.estimation.distributed import dask_executor

            executor = stack.enter_context(dask_executor(settings.scheduler, settings.workers))
        result, extra = _identify(robot, regressor, train_files, validate_files, settings, progress, executor, stack)
    extra["accumulation"] = (executor.describe() if executor is not None
                             else {"backend": "local", "workers": settings.workers})
    return result, extra


def _bounds(regressor: Regressor, text: str):
    text = text.strip()
    if text.lower() == "none":
        return physical_bounds(regressor.names)
    if text.endswith("%") or text.replace(".", "", 1).isdigit():
        box = default_bounds(regressor.names, regressor.nominal(), parse_fraction(text))
        floor = physical_bounds(regressor.names).lower  # friction and armature stay >= 0 in any box
        return replace(box, lower=np.maximum(box.lower, floor))
    return apply_bounds_file(physical_bounds(regressor.names), text)


def _say(line: str, progress) -> None:
    if progress is not None:
        sys.stderr.write(("\n" if sys.stderr.isatty() else "") + line + "\n")


@dataclass
class _Choice:
    """What the cross-validation chose: cut-off (None: the settings'), prior, the record of it,
    every (cut-off, prior) score, whether scores decided, and the chosen cut-off's folds (for
    ``--friction auto``, else empty)."""

    cutoff: float | None
    prior: float
    selection: dict
    table: dict
    scoring: bool
    folds: list


def _identify(robot: RobotSpec, regressor: Regressor, train_files: list[Path], validate_files: list[Path],
              settings: FitSettings, progress, executor, stack: contextlib.ExitStack) -> tuple[FitResult, dict]:
    from sysid.threads import fork_background, usable_cores

    # processes never outnumber the cores this process may run on, whatever --workers says
    workers = 1 if executor is not None else max(1, min(int(settings.workers), usable_cores()))
    passes = Passes(settings, regressor, workers, executor, progress)
    accumulated = regressor  # the columns the data are summed for (the wide model under --friction auto)
    if is_auto(settings.friction):
        regressor = Regressor(robot, FrictionModel.uniform(
            robot.joints, FRICTION_CANDIDATES[0] + auto_extras(settings.friction),
            stribeck_velocity=settings.stribeck_velocity))

    def view(ne: NormalEquations) -> NormalEquations:
        return ne if regressor is accumulated else ne.select(regressor.names)

    bounds = _bounds(regressor, settings.bounds)
    base = regressor.base
    stats = [LogStats(str(path)) for path in train_files]
    chooses = settings.cutoff_hz == "auto" or settings.prior == "auto" or is_auto(settings.friction)
    if chooses:  # each file decoded once; every later pass reads the decoded samples back
        stores = [stack.enter_context(passes.store(path, stat)) for path, stat in zip(train_files, stats)]
        choice = _choose(regressor, view, bounds, base, train_files, stores, settings, passes, workers, stack)
    else:
        stores = [None] * len(train_files)
        fixed = float(settings.prior)  # type: ignore[arg-type]
        choice = _Choice(None, fixed, {"folds": 0, "cutoff_hz": None, "prior": fixed,
                                       "reason": "cut-off and prior given"}, {}, False, [])
    cutoff, prior, selection = choice.cutoff, choice.prior, choice.selection
    if is_auto(settings.friction):
        default = regressor
        n_folds = len(choice.folds)
        regressor, friction = auto_friction(
            robot, default, accumulated.friction, choice.folds if n_folds >= 2 else [],
            lambda reg: _bounds(reg, settings.bounds), replace(settings.options, prior=prior, weighting="none"),
            auto_extras(settings.friction), one_way_joints(stats, robot.joints))
        if regressor is not default:
            bounds, base = _bounds(regressor, settings.bounds), regressor.base
        selection["friction"] = friction
        _say((f"friction chosen by cross-validation over {n_folds} held-out folds: " if n_folds >= 2 else
              "friction: ") + ", ".join(f"{j} {v}" for j, v in friction["chosen"].items()) + f"; {friction['reason']}",
             progress)
    # the fit: one pass over each whole file with the chosen options, the pass a fit given those
    # options makes (same preprocessing, trim and windows: the same samples and sums)
    fitted = [passes.normal_equations(path, cutoff, store=store, stats=None if chooses else stat)
              for path, store, stat in zip(train_files, stores, stats)]
    diagnostics = diagnose(stats, robot, regressor.friction)

    def validation_passes() -> list:
        return [passes.normal_equations(path, cutoff, report=False) for path in validate_files]

    # the validation files' passes do not depend on the fit: in a forked worker meanwhile
    with fork_background(validation_passes, workers if validate_files else 1, in_child=passes.quiet.set) as later:
        result, selection, prior = _fit_with_fallbacks(regressor, [[ne] for ne, _ in fitted], view, bounds, base,
                                                       settings, choice.table, cutoff, prior, choice.scoring,
                                                       selection)
        validated = later.result()
    result = replace(result, warnings=tuple(f"data: {w}" for w in diagnostics) + result.warnings)
    result = replace(result, validation=tuple((str(path), metrics_of(view(ne), result.phi))
                                              for path, (ne, _) in zip(validate_files, validated)))
    inputs = [{k: v for k, v in info.items() if k != "dt"} for _, info in fitted]
    validation_inputs = [{k: v for k, v in info.items() if k != "dt"} for _, info in validated]
    extra = {"inputs": inputs, "validation_inputs": validation_inputs,
             "preprocessing": inputs[0]["preprocessing"], "n_datasets": len(inputs),
             "selection": selection, "diagnostics": diagnostics, "prior": result.prior}
    return result, extra


def _candidates(settings: FitSettings, passes: Passes, files: list[Path], stores: list) -> tuple[tuple, float | None]:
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


def _choose(regressor: Regressor, view, bounds, base, files: list[Path], stores: list, settings: FitSettings,
            passes: Passes, workers: int, stack: contextlib.ExitStack) -> _Choice:
    """Score every (cut-off, prior) candidate on the scoring subset (:mod:`sysid.estimation.cv_subset`)."""
    from sysid.threads import fork_map

    candidates, common_trim = _candidates(settings, passes, files, stores)
    auto_cutoff = bool(candidates)  # too short to compare cut-offs: the rate's fixed default (params.json says so)
    fixed_prior = 0.0 if settings.prior == "auto" else float(settings.prior)
    cv_options = replace(settings.options, prior=fixed_prior, weighting="none")
    priors = PRIOR_CANDIDATES if settings.prior == "auto" else (fixed_prior,)
    cutoffs = candidates or (None,)
    pairs = [(c, w) for c in cutoffs for w in priors]
    first_spec = [passes.spec(path, cutoffs[0], common_trim) for path in files]
    trims = [spec.trim_samples(passes.dts[path]) for spec, path in zip(first_spec, files)]
    shares = file_budgets([s.n_samples - 2 * t for s, t in zip(stores, trims)], cv_subset.SCORE_SAMPLES)
    plans = [None if share is None else plan_segments(store.n_samples, trim, spec.decimate, share)
             for share, store, trim, spec in zip(shares, stores, trims, first_spec)]
    keep_parts = is_auto(settings.friction)  # only --friction auto uses the chosen cut-off's folds

    def candidate(c) -> tuple[dict, list, int]:
        parts_by_file = []
        for path, store, plan in zip(files, stores, plans):
            spec, dt = passes.spec(path, c, common_trim), passes.dts[path]
            if plan is None:  # the whole file, in CV_BLOCKS time blocks cut from the fit's own windows
                parts = FoldGroups()
                passes.normal_equations(path, c, store=store, trim_s=common_trim, parts=parts, report=False, pool=False,
                                        part_size=cv_chunk(store.n_samples, spec, dt) if settings.chunk is None
                                        else None)
            else:  # CV_BLOCKS segments spread over the whole file
                parts = segment_parts(passes.accumulated, store, spec, dt, plan, spec.trim_samples(dt))
            parts_by_file.append(parts)
        folds = _folds(parts_by_file)
        if not keep_parts:  # scored in total only: the sums over all joints (1/n of the work per fold)
            folds = [f.pooled() for f in folds]
        scores = (cv_scores(regressor, [view(f) for f in folds], bounds, cv_options, base, priors)
                  if len(folds) >= 2 and len(pairs) > 1 else {})
        return scores, folds if keep_parts else [], len(folds)

    if all(plan is None for plan in plans):  # short files only: each pass reuses the last one's freed arrays
        stack.enter_context(reuse_freed_arrays())
    # the candidates are independent passes: one per forked worker, each returning its scores (and
    # folds under --friction auto); the same numbers as one after the other
    go_parallel = workers > 1 and len(cutoffs) > 1 and passes.executor is None
    results = fork_map(candidate, cutoffs, workers, in_child=passes.quiet.set) if go_parallel \
        else (candidate(c) for c in cutoffs)
    table: dict[tuple, float | None] = {}
    kept: dict = {}
    n_folds = 0
    for c, (scores, folds, n_folds) in zip(cutoffs, results):
        table.update({(c, w): v for w, v in scores.items()})
        if not kept or _best_of(table, c) < _best_of(table, kept["cutoff"]):
            kept.update(cutoff=c, folds=folds)
    scored = sum(s.n_samples - 2 * t if p is None else sum(b - a for a, b in p)
                 for s, t, p in zip(stores, trims, plans))
    how = {"common_trim_s": common_trim, "scored_samples": int(scored),
           "segments": [None if p is None else [list(ab) for ab in p] for p in plans]}
    if not (n_folds >= 2 and len(pairs) > 1):
        cutoff, prior = pairs[0]
        return _Choice(cutoff, prior, {"folds": n_folds, "cutoff_hz": cutoff, "prior": prior, **how,
                                       "reason": "too few files or samples for cross-validation: the first candidate"},
                       table, False, kept["folds"])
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
    _say(f"preprocessing and prior chosen by cross-validation over {n_folds} held-out {kind}: "
         + (f"cut-off {cutoff:g} Hz, " if cutoff is not None else "") + f"prior {prior:g} "
         f"(RMSE {best:.4g} N·m); alternatives: "
         + ", ".join(f"{k} {v:.4g}" for k, v in sorted(labels.items(), key=lambda kv: kv[1] or 1e300)[:6]
                     if v is not None), passes.progress)
    return _Choice(cutoff if auto_cutoff else None, prior, selection, table, True, kept["folds"])


def _folds(parts_by_file: list[list]) -> list:
    """Whole files are the folds when there are several (different trajectories: the honest test of
    what the fit must do, predict motion it was not fitted on), else the one file's time blocks."""
    if len(parts_by_file) >= 2:
        out = []
        for ps in parts_by_file:
            total = ps[0]
            for p in ps[1:]:
                total = total + p
            out.append(total)
        return out
    return list(parts_by_file[0])


def _fit_with_fallbacks(regressor: Regressor, chosen_parts: list[list], view, bounds, base, settings: FitSettings,
                        table: dict, cutoff, prior: float, scoring: bool, selection: dict):
    """The fit of the chosen candidate's sums, and (selection, prior) as updated by a fallback.

    Raises:
        SolverError: the fit failed, and so did every fallback prior (when the prior was chosen).
    """
    flat = [p for ps in chosen_parts for p in ps]
    total = flat[0]
    for part in flat[1:]:
        total = total + part
    total = view(total)
    # a prior the user left to cross-validation whose fit fails (the LMI step runs out of
    # iterations: met on the Kinova current logs at 12 Hz without a prior) falls back to the
    # next-best weights at the same cut-off, said in a named warning; a given prior fails as asked
    fallbacks = sorted((v, w) for (c, w), v in table.items() if c == cutoff and w != prior and v is not None) \
        if scoring and settings.prior == "auto" else []
    failures: list[str] = []
    for w in [prior] + [w for _, w in fallbacks[:MAX_PRIOR_FALLBACKS]]:
        try:
            result = fit_normal_equations(regressor, total, bounds, replace(settings.options, prior=w), base=base)
        except SolverError as exc:
            if w == prior and not fallbacks:
                raise
            failures.append(f"prior {w:g}: {exc}")
            continue
        break
    else:
        where = f" at cut-off {cutoff:g} Hz" if cutoff is not None else ""
        raise SolverError(f"every prior tried{where} failed; give --prior (and --cutoff) or drop --consistency lmi "
                          f"({'; '.join(failures)})")
    if failures:
        selection = {**selection, "prior": w, "fallback": failures}
        result = replace(result, warnings=(f"fit-fallback: the cross-validated choice failed ({failures[0]}); fitted "
                                           f"with the next-best prior {w:g} instead",) + result.warnings)
    return result, selection, w


def _best_of(table: dict, cutoff) -> float:
    """The smallest score of ``cutoff`` over its priors (inf when none succeeded or none scored)."""
    scores = [v for (c, _), v in table.items() if c == cutoff and v is not None]
    return min(scores, default=math.inf)
