"""`sysid fit` end to end: datasets in, verified parameters and params.json out."""

from __future__ import annotations

import contextlib
import os
import warnings
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np

from sysid.errors import DatasetWarning, InputError, SolverError
from sysid.estimation.cv_subset import CV_BLOCKS
from sysid.estimation.delay_stage import (beside_the_delay, choose_delay_at, undelayed_passes,
                                          without_delay_meanwhile)
from sysid.estimation.bounds import apply_bounds_file, default_bounds, parse_fraction, physical_bounds
from sysid.estimation.diagnostics import LogStats, diagnose, implausible_warnings, one_way_joints, still_joints
from sysid.estimation.fit_inputs import check_recordings, dataset_warnings, snapshot_inputs
from sysid.estimation.fit import FitResult, fit_normal_equations, metrics_of
from sysid.estimation.identifiability import identifiability
from sysid.estimation.option_choice import Choice, choose_options
from sysid.estimation.passes import BLOCK_SAMPLES, Passes, sha256_of
from sysid.estimation.settings import FitSettings
from sysid.heap import reuse_freed_arrays
from sysid.model.robot import RobotSpec
from sysid.estimation.friction_select import FRICTION_CANDIDATES, auto_extras, auto_friction, is_auto, wide_model
from sysid.progress import say_finding
from sysid.regressor.friction import DEFAULT_STRIBECK_VELOCITY, FrictionModel
from sysid.regressor.normal_equations import NormalEquations, summed
from sysid.regressor.regressor import Regressor
from sysid.signals.filtering import Preprocessing

__all__ = ["FitSettings", "check_identifiability", "identify", "expand_inputs", "sha256_of", "BLOCK_SAMPLES",
           "CV_BLOCKS"]

#: Next-best prior weights tried when the cross-validated one's fit fails (see ``_fit_with_fallbacks``).
MAX_PRIOR_FALLBACKS = 2


def expand_inputs(paths: Sequence[str | Path]) -> list[Path]:
    """Files as given (datasets, or logs a :class:`~sysid.acquisition.import_source.LogSource` reads),
    directories expanded to their ``*.mcap`` files (sorted).

    Raises:
        InputError: a path does not exist or a directory holds no MCAP file.
        FileFormatError: a pipe, FIFO, device or symbolic-link loop (:func:`sysid.paths.check_input`).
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
            if os.path.lexists(path):  # a pipe, device or symlink loop: said as such
                from sysid.paths import check_input

                check_input(path, what="log")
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
        The fit, and the extra ``fit`` block of params.json (preprocessing, inputs, validation,
        identifiability). With ``settings.check_only`` nothing is fitted and the fit is None:
        :func:`check_identifiability` is that call.
    """
    regressor = _regressor(robot, settings.friction, settings.stribeck_velocity)
    train_files = expand_inputs(train)
    validate_files = expand_inputs(validate) if validate else []
    if not train_files:
        raise InputError("no training dataset given; pass at least one .mcap file")
    snapshot = snapshot_inputs(train_files, validate_files)  # the hashes params.json records
    read = settings.source.chunks if settings.source is not None else None  # type: ignore[attr-defined]
    if read is None:
        from sysid.dataset import iter_dataset_chunks as read
    if not settings.allow_other_robot:
        check_recordings(robot, [*train_files, *validate_files], read)

    with contextlib.ExitStack() as stack:
        executor = None
        if settings.scheduler is not None:
            from sysid.estimation.distributed import dask_executor

            executor = stack.enter_context(dask_executor(settings.scheduler, settings.workers))
        said = stack.enter_context(dataset_warnings())
        result, extra = _identify(robot, regressor, train_files, validate_files, settings, progress, executor, stack,
                                  dict(snapshot.sha256))
    snapshot.verify()  # nothing replaced meanwhile: the hashes are of the bytes the fit read
    if result is None:  # --- identifiability check only (settings.check_only): no fit ---
        extra["warnings"] = [f"data: {w}" for w in said] + extra["warnings"]
        return result, extra  # type: ignore[return-value]
    if said:  # a truncated input, samples dropped: in params.json too, not only on stderr
        result = replace(result, warnings=tuple(f"data: {w}" for w in said) + result.warnings)
    result = replace(result, warnings=result.warnings + tuple(implausible_warnings(result)))
    from sysid.threads import cap_workers

    extra["accumulation"] = (executor.describe() if executor is not None
                             else {"backend": "local", "workers": cap_workers(settings.workers)})
    return result, extra


def check_identifiability(robot: RobotSpec, train: Sequence[str | Path], settings: FitSettings = FitSettings(),
                          progress: Callable[[str, int, int], None] | None = None) -> dict:
    """``sysid fit --check-only``: what the training data can identify, without fitting.

    The same reading, preprocessing, cross-validated choices (cut-off, prior weight, friction
    when ``auto``) and sums as :func:`identify`, then :func:`sysid.estimation.identifiability.identifiability`
    at the chosen prior weight; no QP, no consistency step.

    Returns:
        ``{"identifiability": ..., "inputs", "preprocessing", "selection", "warnings", "n_samples"}``.
    """
    _, extra = identify(robot, train, (), replace(settings, check_only=True), progress)
    return extra


def _bounds(regressor: Regressor, text: str):
    text = text.strip()
    if text.lower() == "none":
        return physical_bounds(regressor.names)
    if text.endswith("%") or text.replace(".", "", 1).isdigit():
        box = default_bounds(regressor.names, regressor.nominal(), parse_fraction(text))
        floor = physical_bounds(regressor.names).lower  # friction and armature stay >= 0 in any box
        return replace(box, lower=np.maximum(box.lower, floor))
    return apply_bounds_file(physical_bounds(regressor.names), text)


def _identify(robot: RobotSpec, regressor: Regressor, train_files: list[Path], validate_files: list[Path],
              settings: FitSettings, progress, executor, stack: contextlib.ExitStack,
              hashes: dict[Path, str]) -> tuple[FitResult, dict]:
    from sysid.threads import cap_workers

    # processes never outnumber the cores this process may run on, whatever --workers says
    workers = 1 if executor is not None else cap_workers(int(settings.workers))
    passes = Passes(settings, regressor, workers, executor, progress)
    passes.hashes.update(hashes)  # hashed before any read (sysid.estimation.fit_inputs.snapshot_inputs)
    stats = [LogStats(str(path)) for path in train_files]
    chooses = settings.cutoff_hz == "auto" or settings.prior == "auto" or is_auto(settings.friction)
    # each file decoded once, every later pass reading the decoded samples back: in a forked worker
    # while the regressor, bounds and base parameters are set up here
    decoding = stack.enter_context(passes.decoding(train_files, stats)) \
        if chooses or settings.delay == "auto" else None
    accumulated = regressor  # the columns the data are summed for (the wide model under --friction auto)
    if is_auto(settings.friction):
        regressor = Regressor(robot, FrictionModel.uniform(
            robot.joints, FRICTION_CANDIDATES[0] + auto_extras(settings.friction),
            stribeck_velocity=settings.stribeck_velocity))

    def view(ne: NormalEquations) -> NormalEquations:
        return ne if regressor is accumulated else ne.select(regressor.names)

    bounds = _bounds(regressor, settings.bounds)
    base = regressor.base
    # the scoring passes (bounded windows: spread segments, or a short file whole) reuse the last one's
    # freed arrays (sysid.heap); so does the fit's pass of one-block files, not that of a longer one
    scoring_heap = stack.enter_context(contextlib.ExitStack())
    if decoding is not None:
        stores = [stack.enter_context(store) for store in decoding.result()]
        scoring_heap.enter_context(reuse_freed_arrays())
    else:
        stores = [None] * len(train_files)
    one_block = all(store is not None and passes.one_process(store.n_samples) for store in stores)
    # the fit: one pass over each whole file with the chosen options, the pass a fit given those
    # options makes (same preprocessing, trim and windows: the same samples and sums); without a
    # delay, it runs in a worker while the delay is chosen, and is used if none is kept
    def fit_passes(cutoff: float | None) -> list:
        return [passes.normal_equations(path, cutoff, store=store, stats=None if store is not None else stat)
                for path, store, stat in zip(train_files, stores, stats)]

    undelayed = undelayed_passes(fit_passes, passes)
    spare = None  # the candidates' worker, kept for that pass (sysid.threads.Spare: its heap is warm)
    if beside_the_delay(settings, workers, passes, one_block):
        from sysid.threads import Spare

        spare = stack.enter_context(Spare(undelayed))
    if chooses:
        choice = choose_options(regressor, view, bounds, base, train_files, stores, settings, passes, workers,
                                frozenset(one_way_joints(stats, robot.joints)), spare)
        if choice.metric == "entropic":  # the fit, its fallbacks and the check use the chosen metric
            settings = replace(settings, prior_metric="entropic")
    else:
        choice = Choice.given(float(settings.prior))  # type: ignore[arg-type]
    cutoff, prior, selection = choice.cutoff, choice.prior, choice.selection
    if is_auto(settings.friction):
        default = regressor
        regressor = _choose_friction(robot, regressor, accumulated, choice, stats, settings, progress)
        if regressor is not default:
            bounds, base = _bounds(regressor, settings.bounds), regressor.base
    with without_delay_meanwhile(undelayed, cutoff, spare, workers) as beside:
        # the torque channel's delay (sysid.estimation.delay_choice): chosen at the chosen options
        choose_delay_at(regressor, view, bounds, base, train_files, stores, settings, passes, choice,
                        regressor is accumulated, progress, 1 if beside is not None else workers)
        if not one_block:
            scoring_heap.close()
        if beside is not None and passes.delay_s == 0.0:
            fitted, said = beside.result()
            for call in said:  # the worker's progress, said here in its order (stage lines count the passes)
                passes.progress(*call)  # type: ignore[misc]
        else:
            if beside is not None:
                beside.close()  # a delay was kept: its passes, not these
            fitted = fit_passes(cutoff)
    diagnostics = diagnose(stats, robot, regressor.friction)

    # --- identifiability check (sysid.estimation.identifiability): before the solve ---
    def check(weight: float) -> dict:
        return _identifiability_record(regressor, view(summed([ne for ne, _ in fitted])), base, weight,
                                       settings, stats, robot)

    if settings.check_only:
        inputs = [{k: v for k, v in info.items() if k != "dt"} for _, info in fitted]
        return None, {"identifiability": check(prior), "inputs": inputs, "preprocessing": inputs[0]["preprocessing"],
                      "selection": selection, "warnings": [f"data: {w}" for w in diagnostics],
                      "n_samples": sum(ne.n_samples for ne, _ in fitted)}
    # --- end of the check-only hook ---

    result, extra, prior = _fit_and_validate(regressor, view, bounds, base, settings, passes, choice, fitted,
                                             validate_files, workers, diagnostics)
    extra["identifiability"] = check(prior)  # at the prior the fit used (after any fallback)
    return result, extra


def _identifiability_record(regressor: Regressor, total: NormalEquations, base, weight: float,
                            settings: FitSettings, stats: list[LogStats], robot: RobotSpec) -> dict:
    """The identifiability check's record of the training sums ``total`` at the prior ``weight``.

    The check's prior is the diagonal Euclidean one: an entropic fit's weight does not scale it, so
    such a fit is measured against the reference prior, and the record says so."""
    entropic = settings.options.prior_metric == "entropic"
    record = identifiability(regressor, total, base, 0.0 if entropic else weight,
                             one_way_joints(stats, robot.joints), still_joints(stats, robot.joints)).to_dict()
    if entropic:
        record["fit_prior_metric"] = "entropic"
        record["measured_against"] = ("the Euclidean reference prior (the fit's entropic prior couples each "
                                      "link's parameters and has no diagonal weight to measure against)")
    return record


def _fit_and_validate(regressor: Regressor, view, bounds, base, settings: FitSettings, passes: Passes, choice: Choice,
                      fitted: list, validate_files: list[Path], workers: int,
                      diagnostics: list[str]) -> tuple[FitResult, dict, float]:
    """The solve on the training sums (:func:`_fit_with_fallbacks`) while a forked worker makes the
    validation files' passes; the fit with its validation metrics and warnings, the ``fit`` block's
    extra keys, and the prior weight the fit used."""
    from sysid.threads import fork_background

    cutoff, prior, selection = choice.cutoff, choice.prior, choice.selection

    def validation_passes() -> tuple[list, list]:
        # the warnings raised on the way (a truncated file: DatasetWarning) come back with the sums,
        # to be said by this process, into params.json too, when the passes ran in a forked worker
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", DatasetWarning)
            sums = [passes.normal_equations(path, cutoff, report=False) for path in validate_files]
        return sums, [(str(w.message), w.category) for w in caught]

    # the validation files' passes do not depend on the fit: in a forked worker meanwhile
    with fork_background(validation_passes, workers if validate_files else 1, in_child=passes.quiet.set) as later:
        result, selection, prior = _fit_with_fallbacks(regressor, [[ne] for ne, _ in fitted], view, bounds, base,
                                                       settings, choice.table, cutoff, prior, choice.scoring,
                                                       selection, _noise_kept([info for _, info in fitted]))
        validated, caught = later.result()
    for message, category in caught:
        warnings.warn(message, category, stacklevel=2)
    result = replace(result, warnings=tuple(f"data: {w}" for w in diagnostics) + result.warnings)
    result = replace(result, validation=tuple((str(path), metrics_of(view(ne), result.phi))
                                              for path, (ne, _) in zip(validate_files, validated)))
    inputs = [{k: v for k, v in info.items() if k != "dt"} for _, info in fitted]
    validation_inputs = [{k: v for k, v in info.items() if k != "dt"} for _, info in validated]
    extra = {"inputs": inputs, "validation_inputs": validation_inputs,
             "preprocessing": inputs[0]["preprocessing"], "n_datasets": len(inputs),
             "selection": selection, "diagnostics": diagnostics, "prior": result.prior, "delay": selection["delay"]}
    return result, extra, prior


def _choose_friction(robot: RobotSpec, regressor: Regressor, accumulated: Regressor, choice: Choice,
                     stats: list[LogStats], settings: FitSettings, progress) -> Regressor:
    """``--friction auto``: each joint's terms by cross-validation on the chosen cut-off's folds
    (:func:`sysid.estimation.friction_select.auto_friction`), recorded in ``choice.selection``;
    the regressor of the chosen terms."""
    n_folds = len(choice.folds)
    chosen, friction = auto_friction(
        robot, regressor, accumulated.friction, choice.folds if n_folds >= 2 else [],
        lambda reg: _bounds(reg, settings.bounds), replace(settings.options, prior=choice.prior, weighting="none"),
        auto_extras(settings.friction), one_way_joints(stats, robot.joints))
    choice.selection["friction"] = friction
    say_finding((f"friction chosen by cross-validation over {n_folds} held-out folds: " if n_folds >= 2 else
                 "friction: ") + ", ".join(f"{j} {v}" for j, v in friction["chosen"].items())
                + f"; {friction['reason']}", progress)
    return chosen


def _noise_kept(inputs: list[dict]) -> float | None:
    """The fraction of white noise the training files' torque filter keeps (None: not filtered, or
    files at different rates), for the fit's noise floor estimate."""
    from sysid.signals.filtering import noise_pass_fraction

    specs = {(info["dt"], *(info["preprocessing"].get(k) for k in ("cutoff_hz", "order", "torque"))) for info in inputs}
    if len(specs) != 1:
        return None
    pre, dt = inputs[0]["preprocessing"], inputs[0]["dt"]
    if pre.get("torque") == "none":
        return None
    spec = Preprocessing(**{k: pre[k] for k in ("cutoff_hz", "order", "decimate", "velocity", "trim_s", "torque")})
    return noise_pass_fraction(spec, dt)


def _fit_with_fallbacks(regressor: Regressor, chosen_parts: list[list], view, bounds, base, settings: FitSettings,
                        table: dict, cutoff, prior: float, scoring: bool, selection: dict,
                        noise_kept: float | None = None):
    """The fit of the chosen candidate's sums, and (selection, prior) as updated by a fallback.

    Raises:
        SolverError: the fit failed, and so did every fallback prior (when the prior was chosen).
    """
    flat = [p for ps in chosen_parts for p in ps]
    total = flat[0]
    for part in flat[1:]:
        total = total + part
    total = view(total)
    if settings.options.prior_metric == "entropic" and settings.prior == "auto":
        scoring = False  # the cross-validated weights were Euclidean ones: none is a fallback for this one
        if selection.get("prior_metric") != "entropic":
            # --- too few folds for the entropic choice (sysid.estimation.entropic_choice): the weight by
            # evidence at the chosen cut-off ---
            from sysid.estimation.evidence import evidence_weight

            prior, record = evidence_weight(regressor, total, bounds, settings.options, base)
            selection = {**selection, "prior": prior, "prior_metric": "entropic", "prior_rule": record}
    # a prior the user left to cross-validation whose fit fails (the LMI step runs out of
    # iterations: met on the Kinova current logs at 12 Hz without a prior) falls back to the
    # next-best weights at the same cut-off, said in a named warning; a given prior fails as asked
    fallbacks = sorted((v, w) for (c, w), v in table.items() if c == cutoff and w != prior and v is not None) \
        if scoring and settings.prior == "auto" else []
    failures: list[str] = []
    for w in [prior] + [w for _, w in fallbacks[:MAX_PRIOR_FALLBACKS]]:
        try:
            result = fit_normal_equations(regressor, total, bounds, replace(settings.options, prior=w), base=base,
                                          noise_kept=noise_kept)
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
