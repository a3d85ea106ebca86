"""`sysid fit` end to end: datasets in, verified parameters and params.json out."""

from __future__ import annotations

import contextlib
import math
import os
import sys
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from sysid.errors import DatasetWarning, InputError, SolverError
from sysid.estimation.cv_subset import CV_BLOCKS
from sysid.estimation.bounds import apply_bounds_file, default_bounds, parse_fraction, physical_bounds
from sysid.estimation.diagnostics import LogStats, diagnose, implausible_warnings, one_way_joints, still_joints
from sysid.estimation.fit_inputs import check_recordings, dataset_warnings, snapshot_inputs
from sysid.estimation.fit import MAX_PRIOR, FitOptions, FitResult, fit_normal_equations, metrics_of
from sysid.estimation.identifiability import identifiability
from sysid.estimation.option_choice import Choice, choose_options
from sysid.estimation.passes import BLOCK_SAMPLES, Passes, sha256_of
from sysid.model.robot import RobotSpec
from sysid.estimation.friction_select import FRICTION_CANDIDATES, auto_extras, auto_friction, is_auto, wide_model
from sysid.regressor.friction import DEFAULT_STRIBECK_VELOCITY, DEFAULT_TERMS, FrictionModel
from sysid.regressor.normal_equations import NormalEquations
from sysid.regressor.regressor import Regressor
from sysid.signals.filtering import Preprocessing

__all__ = ["FitSettings", "check_identifiability", "identify", "expand_inputs", "sha256_of", "BLOCK_SAMPLES",
           "CV_BLOCKS"]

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
        allow_other_robot: fit recordings whose metadata names another robot, or other motors
            (:func:`sysid.estimation.fit_inputs.check_recording`), instead of refusing them.
        check_only: stop before the solve: :func:`check_identifiability` (the same reading,
            choices and sums as the fit, then :mod:`sysid.estimation.identifiability`).
        delay: the torque channel's delay behind the kinematics: ``"off"`` (default: none; why,
            :mod:`sysid.estimation.delay_choice`), ``"auto"`` (chosen by cross-validation) or
            seconds [s].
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
    allow_other_robot: bool = False
    check_only: bool = False
    delay: float | str = "off"

    def __post_init__(self) -> None:
        from sysid.estimation.delay_choice import parse_delay

        object.__setattr__(self, "delay", parse_delay(self.delay))  # "auto", "off" or seconds; else one line
        if isinstance(self.cutoff_hz, str) and self.cutoff_hz != "auto":
            raise InputError(f"--cutoff must be auto or a frequency in Hz, got {self.cutoff_hz!r}")
        if isinstance(self.prior, str) and self.prior != "auto":
            raise InputError(f"--prior must be auto, 0 or a weight, got {self.prior!r}")
        if not isinstance(self.prior, str) and not (0 <= self.prior <= MAX_PRIOR):
            raise InputError(f"--prior {self.prior:.6g}: expected auto or a weight in [0, {MAX_PRIOR:g}] (relative to "
                             "the data: 1e6 already means the nominal model); e.g. --prior 0.01")

    def preprocessing(self, dt: float, cutoff_hz: float | None = None) -> Preprocessing:
        """The preprocessing for data sampled every dt [s] (with ``cutoff_hz`` when given)."""
        spec = Preprocessing.default_for(dt)
        cutoff = cutoff_hz if cutoff_hz is not None else (None if self.cutoff_hz == "auto" else self.cutoff_hz)
        overrides = {k: v for k, v in (("cutoff_hz", cutoff), ("order", self.order),
                                       ("decimate", self.decimate), ("velocity", self.velocity),
                                       ("torque", self.torque), ("trim_s", self.trim_s),
                                       ("delay_s", None if isinstance(self.delay, str) else float(self.delay)))
                     if v is not None}
        spec = replace(spec, **overrides)
        spec.check_rate(dt)
        return spec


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


def _say(line: str, progress) -> None:
    if progress is not None:
        sys.stderr.write(("\n" if sys.stderr.isatty() else "") + line + "\n")


def _identify(robot: RobotSpec, regressor: Regressor, train_files: list[Path], validate_files: list[Path],
              settings: FitSettings, progress, executor, stack: contextlib.ExitStack,
              hashes: dict[Path, str]) -> tuple[FitResult, dict]:
    from sysid.threads import cap_workers, fork_background

    # processes never outnumber the cores this process may run on, whatever --workers says
    workers = 1 if executor is not None else cap_workers(int(settings.workers))
    passes = Passes(settings, regressor, workers, executor, progress)
    passes.hashes.update(hashes)  # hashed before any read (sysid.estimation.fit_inputs.snapshot_inputs)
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
    if chooses or settings.delay == "auto":  # each file decoded once; every later pass reads the decoded samples back
        stores = [stack.enter_context(passes.store(path, stat)) for path, stat in zip(train_files, stats)]
    else:
        stores = [None] * len(train_files)
    if chooses:
        choice = choose_options(regressor, view, bounds, base, train_files, stores, settings, passes, workers, stack)
    else:
        fixed = float(settings.prior)  # type: ignore[arg-type]
        choice = Choice(None, fixed, {"folds": 0, "cutoff_hz": None, "prior": fixed,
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
    # --- the torque channel's delay (sysid.estimation.delay_choice): chosen at the chosen options
    from sysid.estimation.delay_choice import choose_delay, given_delay

    # no delay's score is the chosen pair's, when its folds were scored with this regressor
    without = choice.table.get((choice.cutoff, prior)) if choice.scoring and regressor is accumulated else None
    delay = (choose_delay(regressor, view, bounds, base, train_files, stores, settings, passes, cutoff, prior,
                          selection, workers, without) if settings.delay == "auto" else given_delay(settings.delay))
    passes.delay_s = delay.delay_s  # the fit's and the validation files' passes
    selection["delay"] = delay.record
    if settings.delay == "auto":
        _say(f"delay of the torque behind the kinematics: {1e3 * delay.delay_s:.3g} ms; {delay.record['reason']}",
             progress)
    # --- end of the delay
    # the fit: one pass over each whole file with the chosen options, the pass a fit given those
    # options makes (same preprocessing, trim and windows: the same samples and sums)
    fitted = [passes.normal_equations(path, cutoff, store=store, stats=None if store is not None else stat)
              for path, store, stat in zip(train_files, stores, stats)]
    diagnostics = diagnose(stats, robot, regressor.friction)

    # --- identifiability check (sysid.estimation.identifiability): before the solve ---
    def check(weight: float) -> dict:
        total = fitted[0][0]
        for ne, _ in fitted[1:]:
            total = total + ne
        return identifiability(regressor, view(total), base, weight, one_way_joints(stats, robot.joints),
                               still_joints(stats, robot.joints)).to_dict()

    if settings.check_only:
        inputs = [{k: v for k, v in info.items() if k != "dt"} for _, info in fitted]
        return None, {"identifiability": check(prior), "inputs": inputs, "preprocessing": inputs[0]["preprocessing"],
                      "selection": selection, "warnings": [f"data: {w}" for w in diagnostics],
                      "n_samples": sum(ne.n_samples for ne, _ in fitted)}
    # --- end of the check-only hook ---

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
                                                       selection, _noise_kept([info for _, info in fitted]),
                                                       choice.blocks)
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
             "selection": selection, "diagnostics": diagnostics, "prior": result.prior, "delay": selection["delay"],
             "identifiability": check(prior)}  # at the prior the fit used (after any fallback)
    return result, extra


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
                        noise_kept: float | None = None, blocks: Sequence = ()):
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
        # --- the entropic prior's weight at the chosen cut-off: leave-one-block-out cross-validation
        # (sysid.estimation.entropic_choice), or by evidence when there are too few blocks ---
        if len(blocks) >= 2:
            from sysid.estimation.entropic_choice import entropic_cv

            prior, record = entropic_cv(regressor, [view(b) for b in blocks], bounds, settings.options, base)
        else:
            from sysid.estimation.evidence import evidence_weight

            prior, record = evidence_weight(regressor, total, bounds, settings.options, base)
        selection = {**selection, "prior": prior, "prior_metric": "entropic", "prior_rule": record}
        scoring = False  # the cross-validated weights were Euclidean ones: none is a fallback for this one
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
