"""`sysid fit` end to end: datasets in, verified parameters and params.json out."""

from __future__ import annotations

import os

import contextlib
import hashlib
import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from sysid.errors import InputError, SolverError
from sysid.estimation.accumulate import dataset_normal_equations, uniform_dt
from sysid.estimation.bounds import apply_bounds_file, default_bounds, parse_fraction, physical_bounds
from sysid.estimation.diagnostics import LogStats, diagnose, one_way_joints
from sysid.estimation.fit import FitOptions, FitResult, fit_normal_equations, metrics_of
from sysid.estimation.select import PRIOR_CANDIDATES, cutoff_candidates, cv_scores
from sysid.heap import reuse_freed_arrays
from sysid.model.robot import RobotSpec
from sysid.estimation.friction_select import FRICTION_CANDIDATES, auto_extras, auto_friction, is_auto, wide_model
from sysid.regressor.friction import DEFAULT_STRIBECK_VELOCITY, DEFAULT_TERMS, FrictionModel
from sysid.regressor.normal_equations import NormalEquations
from sysid.regressor.regressor import Regressor
from sysid.signals.filtering import Preprocessing

__all__ = ["FitSettings", "identify", "expand_inputs", "sha256_of", "BLOCK_SAMPLES", "CV_BLOCKS", "CV_HEAD_SAMPLES"]

#: Samples read from a log at a time: the fit's memory does not grow with the log's length.
BLOCK_SAMPLES = 50_000
#: Contiguous time blocks per (short) training file for cross-validation.
CV_BLOCKS = 4
#: Next-best prior weights tried when the cross-validated one's fit fails (see ``_identify``).
MAX_PRIOR_FALLBACKS = 2
#: Samples of a long training file (one longer than a block) that the cross-validation passes
#: read, from its start: choosing the cut-off, prior and friction terms needs minutes of data,
#: not hours, and each candidate is a pass (a 1 h, 1 kHz, 12-joint log: 711 s with every
#: candidate over the whole log). The diagnostics and the fit itself read the whole file.
CV_HEAD_SAMPLES = 4 * BLOCK_SAMPLES


class _Counter:
    """Counts the samples of blocks passing through."""

    def __init__(self) -> None:
        self.samples = 0

    def wrap(self, blocks):
        for block in blocks:
            self.samples += block.n_samples
            yield block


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


def sha256_of(path: str | Path) -> str:
    """Hex sha256 of a file's bytes."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _capped(workers: int) -> int:
    """The worker processes a fit on this machine starts (at most the usable cores)."""
    from sysid.threads import cap_workers

    return cap_workers(workers)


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
                             else {"backend": "local", "workers": _capped(settings.workers)})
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


class _FoldGroups(list):
    """A log's windows' normal equations, summed into at most ``2·CV_BLOCKS`` contiguous groups.

    Cross-validation over the time blocks of one log needs a few folds, not one per window: a
    1 h, 1 kHz log has hundreds of windows, and keeping each window's normal equations (with
    their per-joint Gram products, 2.7 MB for 12-joint ever6) for every cut-off candidate held
    5.7 GB, and leaving each out in turn made the cross-validation quadratic in the log's length
    (a 5 min log: 263 s and 1.1 GB against 21 s and 0.48 GB without it). Windows are added to the
    last group until it holds ``size`` of them; past the limit neighbouring groups are merged
    pairwise and ``size`` doubles, so the groups stay contiguous and equal but for the last. A
    log of at most ``2·CV_BLOCKS`` parts keeps one group per part (every short log: its
    CV_BLOCKS time blocks of :func:`_cv_chunk` samples, cut from the fit's own windows).

    With ``pooled`` each window's sums are kept over all joints (:meth:`NormalEquations.pooled`,
    1/n of the memory): for folds that are only scored in total (:func:`cv_score`), and whose
    fit is not made from them (a long file's fit reads the whole file again).
    """

    def __init__(self, limit: int = 2 * CV_BLOCKS, pooled: bool = False) -> None:
        super().__init__()
        self.limit, self.size, self.counts, self.pooled = limit, 1, [], pooled

    def append(self, part) -> None:  # type: ignore[override]
        if self.pooled:
            part = part.pooled()
        if self.counts and self.counts[-1] < self.size:
            self[-1] = self[-1] + part
            self.counts[-1] += 1
        else:
            super().append(part)
            self.counts.append(1)
        if len(self) > self.limit:
            pairs = range(0, len(self), 2)
            merged = [self[i] + self[i + 1] if i + 1 < len(self) else self[i] for i in pairs]
            self.counts = [sum(self.counts[i:i + 2]) for i in pairs]
            self[:] = merged
            self.size *= 2


def _cv_chunk(n_samples: int, spec: Preprocessing, dt: float) -> int:
    kept = max(n_samples - 2 * spec.trim_samples(dt), spec.decimate)
    chunk = int(math.ceil(kept / CV_BLOCKS))
    return max(spec.decimate, chunk + (-chunk) % spec.decimate)


def _identify(robot: RobotSpec, regressor: Regressor, train_files: list[Path], validate_files: list[Path],
              settings: FitSettings, progress, executor, stack: contextlib.ExitStack) -> tuple[FitResult, dict]:
    import itertools
    import threading

    from sysid.dataset import iter_dataset_chunks
    from sysid.threads import cap_workers, fork_background, fork_map

    whole: dict[Path, object] = {}  # logs shorter than one block, by path
    hashes: dict[Path, str] = {}  # sha256 of each input, by path
    quiet = threading.Event()  # set in forked candidate workers: the parent alone reports progress

    def normal_equations(path: Path, cutoff: float | None = None, parts: list | None = None,
                         stats: LogStats | None = None, trim_s: float | None = None,
                         head: bool = False) -> tuple[NormalEquations, dict]:
        source = settings.source
        if path in whole:  # read once, passed over again by each cut-off candidate
            blocks = iter([whole[path]])
        else:
            blocks = (source.chunks(path, BLOCK_SAMPLES) if source is not None  # type: ignore[attr-defined]
                      else iter_dataset_chunks(path, BLOCK_SAMPLES))  # bounded memory, however long the log
        first = next(blocks, None)
        if first is None or first.n_samples < 2:
            raise InputError(f"{path}: fewer than 2 samples; record longer")
        # joints and finite values of every block, this one too, are checked once, where the
        # windows are cut (accumulate.iter_window_tasks)
        if first.n_samples < BLOCK_SAMPLES:  # the whole log is this one block: keep it for the next pass
            whole[path] = first
        dt = uniform_dt(first.t, str(path))
        spec = settings.preprocessing(dt, cutoff)
        if trim_s is not None:
            spec = replace(spec, trim_s=trim_s)
        report = None if progress is None or quiet.is_set() else (lambda d, t: progress(path.name, d, t))
        counted = _Counter()
        part_size = None
        if settings.chunk is None and parts is not None and first.n_samples < BLOCK_SAMPLES:
            # the whole file is in its first block: CV_BLOCKS time blocks cut from the fit's own
            # windows, so the chosen candidate's blocks sum to the fit's data (no second pass)
            part_size = _cv_chunk(first.n_samples, spec, dt)
        if head:  # the file's first CV_HEAD_SAMPLES, whole blocks (a shorter file is read whole)
            blocks = itertools.islice(blocks, max(0, -(-CV_HEAD_SAMPLES // BLOCK_SAMPLES) - 1))
        stream = itertools.chain([first], blocks)
        n_first, first = first.n_samples, None  # the stream holds the block until it is cut (not the whole pass)
        # processes only for a log longer than one block: a shorter one accumulates in well under
        # a second here, less than starting a pool costs (measured: a 24 s, 100 Hz ever6 fit
        # waited 2.4 s of 7.6 s on pools started for its cross-validation passes)
        workers = 1 if executor is not None or n_first < BLOCK_SAMPLES else settings.workers
        if stats is not None:
            stream = stats.watch(stream)
        ne = dataset_normal_equations(accumulated, counted.wrap(stream), spec, dt,
                                      settings.chunk, workers, report,
                                      where=str(path), executor=executor, parts=parts, part_size=part_size)
        if path not in hashes:  # once per file, not per pass (a 1 h, 1 kHz log is gigabytes)
            hashes[path] = sha256_of(path)
        info = {"path": str(path), "sha256": hashes[path], "samples_raw": counted.samples,
                "samples_used": ne.n_samples, "preprocessing": spec.to_dict(dt), "dt": dt,
                **(source.describe(path) if source is not None else {})}  # type: ignore[attr-defined]
        return ne, info

    accumulated = regressor  # the columns the data are summed for (the wide model under --friction auto)
    if is_auto(settings.friction):
        regressor = Regressor(robot, FrictionModel.uniform(
            robot.joints, FRICTION_CANDIDATES[0] + auto_extras(settings.friction),
            stribeck_velocity=settings.stribeck_velocity))

    def view(ne: NormalEquations) -> NormalEquations:
        return ne if regressor is accumulated else ne.select(regressor.names)

    bounds = _bounds(regressor, settings.bounds)
    base = regressor.base
    fixed_prior = 0.0 if settings.prior == "auto" else float(settings.prior)
    cv_options = replace(settings.options, prior=fixed_prior, weighting="none")

    # first pass: the data diagnostics, and the first (or only) cut-off's blocks
    auto_cutoff = settings.cutoff_hz == "auto"
    candidates: tuple[float, ...] = ()
    read = settings.source.chunks if settings.source is not None else iter_dataset_chunks  # type: ignore[attr-defined]
    heads: dict[Path, tuple[float, int]] = {}  # path -> (dt, samples capped at one block), read once
    if auto_cutoff or settings.prior == "auto" or is_auto(settings.friction):
        for path in train_files:
            first = _first_block(path, read)
            if first.n_samples < BLOCK_SAMPLES:  # the whole file: every pass reuses this read
                whole[path] = first
            heads[path] = (uniform_dt(first.t, str(path)), first.n_samples)
            del first  # a long file's first block (19 MB for 12 joints) is not kept through the fit
    if auto_cutoff:
        heads_list = list(heads.values())
        candidates = tuple(c for c in cutoff_candidates(min(dt for dt, _ in heads_list))
                           if all(4 * settings.preprocessing(dt, c).trim_samples(dt) <= n for dt, n in heads_list))
        if not candidates:  # too short to compare cut-offs: the rate's fixed default (params.json says so)
            auto_cutoff = False
        elif settings.trim_s is None:  # every candidate is scored on the same samples: the longest settling
            common_trim = max(settings.preprocessing(dt, c).trim_samples(dt) * dt for dt, _ in heads_list
                              for c in candidates)
    else:
        common_trim = None
    if not auto_cutoff or settings.trim_s is not None:
        common_trim = None
    stats = [LogStats(str(path)) for path in train_files]
    # a long file (more than one block) is cross-validated on its head; its statistics (the
    # data diagnostics) come from one plain read of the whole file
    chooses = auto_cutoff or settings.prior == "auto" or is_auto(settings.friction)
    long_files = {path for path in train_files if chooses and heads[path][1] >= BLOCK_SAMPLES}
    # with a long file, the folds are only scored in total (the fit reads every file again);
    # --friction auto scores them joint by joint
    pool = bool(long_files) and not is_auto(settings.friction)

    def folds(parts_by_file: list[list]) -> list:
        # different trajectories are the honest test of what the fit must do (predict motion it
        # was not fitted on): whole files are the folds when there are several, else time blocks
        if len(parts_by_file) >= 2:
            out = []
            for ps in parts_by_file:
                total = ps[0]
                for p in ps[1:]:
                    total = total + p
                out.append(total)
            return out
        return list(parts_by_file[0])

    priors = PRIOR_CANDIDATES if settings.prior == "auto" else (fixed_prior,)
    pairs = [(c, w) for c in (candidates or (None,)) for w in priors]
    table: dict[tuple, float | None] = {}
    # each cut-off is scored as soon as its blocks are accumulated, for every prior at once; only
    # the best cut-off so far keeps its blocks (the friction choice and the fit need them), so
    # memory holds two candidates' blocks, not all of them
    kept: dict = {}
    # a candidate returns its blocks only where they are used, by --friction auto; else each
    # file's sum (the fit's data: the blocks are cut from the fit's own windows), as the blocks of
    # every forked candidate at once would cost the parent their memory (16 groups of 4 MB per
    # candidate for a 12-joint arm)
    keep_parts = is_auto(settings.friction)

    def keep(c, scores: dict, parts_by_file: list, inputs: list) -> None:
        table.update({(c, w): v for w, v in scores.items()})
        if not kept or _best_of(table, c) < _best_of(table, kept["cutoff"]):
            kept.update(cutoff=c, parts=parts_by_file, inputs=inputs)

    def candidate(c, watch: Sequence[LogStats | None] | None = None) -> tuple[dict, list, list, int]:
        """One cut-off's pass and scores (in a forked worker when there are cores to spare), and
        its number of folds; ``watch`` collects the files' statistics on the way."""
        c_parts, c_inputs, c_sums = [], [], []
        for k, path in enumerate(train_files):
            parts = _FoldGroups(pooled=pool)
            ne, info = normal_equations(path, c, parts, None if watch is None else watch[k], trim_s=common_trim,
                                        head=path in long_files)
            c_inputs.append(info)
            c_parts.append(parts)
            c_sums.append([ne])
        n = len(folds(c_parts))
        scores = (cv_scores(regressor, [view(f) for f in folds(c_parts)], bounds, cv_options, base, priors)
                  if n >= 2 and len(pairs) > 1 else {})
        return scores, c_inputs, c_parts if keep_parts else c_sums, n

    if chooses and not long_files:  # short files only: each pass reuses the last one's freed arrays
        stack.enter_context(reuse_freed_arrays())
    for path, stat in zip(train_files, stats):  # a long file's statistics: one plain read of the whole file
        if path in long_files:
            for _ in stat.watch(read(path, BLOCK_SAMPLES)):
                pass
    # the candidates are independent passes: one per forked worker (one per usable core by
    # default), each returning its scores and sums, not its blocks; the same numbers as one after
    # the other. Not with a Dask executor (it has its own workers), nor with a long file, whose
    # passes already spread their windows over the workers (nested pools would multiply them)
    workers = 1 if executor is not None or long_files else cap_workers(settings.workers)
    cutoffs = candidates or (None,)
    if workers > 1 and len(cutoffs) > 1:  # short logs only: at most 8 candidates' sums come back at once
        for path, stat in zip(train_files, stats):  # each file is one block, read already
            for _ in stat.watch(iter([whole[path]])):
                pass
        results = iter(fork_map(candidate, cutoffs, workers, in_child=quiet.set))
    else:  # one after the other, each dropped unless it is the best so far; the first collects the statistics
        watch = [None if path in long_files else stat for path, stat in zip(train_files, stats)]
        results = (candidate(c, watch if k == 0 else None) for k, c in enumerate(cutoffs))
    n_folds = 0
    for c, (scores, c_inputs, c_parts, n_folds) in zip(cutoffs, results):
        keep(c, scores, c_parts, c_inputs)
    scoring = n_folds >= 2 and len(pairs) > 1

    if scoring:
        ok = {k: v for k, v in table.items() if v is not None}
        if not ok:
            raise SolverError("--cutoff/--prior auto: every candidate's fit failed; give values")
        cutoff, prior = min(ok, key=ok.get)
        labels = {f"{c:g} Hz, prior {w:g}" if c is not None else f"prior {w:g}": table[(c, w)] for c, w in pairs}
        kind = "files" if len(train_files) >= 2 else "time blocks"
        best = ok[(cutoff, prior)]
        selection = {"folds": n_folds, "fold_kind": kind, "scores_rmse_Nm": labels,
                     "cutoff_hz": cutoff, "prior": prior, "common_trim_s": common_trim,
                     "reason": f"smallest cross-validated RMSE {best:.4g} N·m over {n_folds} held-out {kind} of the "
                               "training data"}
        _say(f"preprocessing and prior chosen by cross-validation over {n_folds} held-out {kind}: "
             + (f"cut-off {cutoff:g} Hz, " if cutoff is not None else "") + f"prior {prior:g} "
             f"(RMSE {best:.4g} N·m); alternatives: "
             + ", ".join(f"{k} {v:.4g}" for k, v in sorted(labels.items(), key=lambda kv: kv[1] or 1e300)[:6]
                         if v is not None), progress)
    else:
        cutoff, prior = pairs[0]
        selection = {"folds": n_folds, "cutoff_hz": cutoff, "prior": prior,
                     "reason": "too few files or samples for cross-validation: the first candidate"}
    if kept["cutoff"] != cutoff:  # cannot happen: the chosen pair's cut-off has the smallest score
        raise SolverError(f"internal: cut-off {cutoff} chosen but the blocks of {kept['cutoff']} kept")
    chosen_parts, chosen_inputs = kept["parts"], kept["inputs"]
    if is_auto(settings.friction):
        default = regressor
        regressor, choice = auto_friction(
            robot, default, accumulated.friction, folds(chosen_parts) if n_folds >= 2 else [],
            lambda reg: _bounds(reg, settings.bounds), replace(cv_options, prior=prior),
            auto_extras(settings.friction), one_way_joints(stats, robot.joints))
        if regressor is not default:
            bounds, base = _bounds(regressor, settings.bounds), regressor.base
        selection["friction"] = choice
        _say((f"friction chosen by cross-validation over {n_folds} held-out folds: " if n_folds >= 2 else
              "friction: ") + ", ".join(f"{j} {v}" for j, v in choice["chosen"].items()) + f"; {choice['reason']}",
             progress)
    diagnostics = diagnose(stats, robot, regressor.friction)
    if long_files:
        # a long file's cross-validation pass read its head only: the fit reads every file again
        # (a short file's blocks were cut from the fit's own windows: their sum is its data). The
        # same samples as the candidates were compared on (the longest settling): on the Kinova
        # torque-sensor logs the chosen cut-off's own, shorter trim gave 20.4 % held out against
        # 21.9 %, but on noise-free 1 kHz MuJoCo logs its edge samples cost 1.4x the true
        # parameters' processing error (0.35x with this trim), and the Kinova gain is within what
        # 8 % more or fewer samples move those logs
        whole_passes = [normal_equations(path, cutoff, trim_s=common_trim) for path in train_files]
        chosen_parts = [[ne] for ne, _ in whole_passes]
        chosen_inputs = [info for _, info in whole_passes]
    chosen_cutoff = chosen_inputs[0]["preprocessing"]["cutoff_hz"]

    def validation_passes() -> list:
        return [normal_equations(path, chosen_cutoff if auto_cutoff else None, trim_s=common_trim)
                for path in validate_files]

    # the validation files' passes do not depend on the fit: in a forked worker meanwhile
    with fork_background(validation_passes, workers if validate_files else 1, in_child=quiet.set) as later:
        result, selection, prior = _fit_with_fallbacks(regressor, chosen_parts, view, bounds, base, settings, table,
                                                       cutoff, prior, scoring, selection)
        passes = later.result()
    result = replace(result, warnings=tuple(f"data: {w}" for w in diagnostics) + result.warnings)
    validation = []
    validation_inputs = []
    for path, (ne, info) in zip(validate_files, passes):
        validation.append((str(path), metrics_of(view(ne), result.phi)))
        validation_inputs.append(info)
    result = replace(result, validation=tuple(validation))
    inputs = [{k: v for k, v in info.items() if k != "dt"} for info in chosen_inputs]
    validation_inputs = [{k: v for k, v in info.items() if k != "dt"} for info in validation_inputs]
    extra = {"inputs": inputs, "validation_inputs": validation_inputs,
             "preprocessing": inputs[0]["preprocessing"], "n_datasets": len(inputs),
             "selection": selection, "diagnostics": diagnostics, "prior": result.prior}
    return result, extra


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


def _first_block(path: Path, iter_chunks):
    """A file's first block of at most :data:`BLOCK_SAMPLES` samples (the whole file when shorter)."""
    first = next(iter_chunks(path, BLOCK_SAMPLES), None)
    if first is None or first.n_samples < 2:
        raise InputError(f"{path}: fewer than 2 samples; record longer")
    return first
