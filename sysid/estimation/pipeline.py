"""`sysid fit` end to end: datasets in, verified parameters and params.json out."""

from __future__ import annotations

import contextlib
import hashlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

from sysid.errors import InputError
from sysid.estimation.accumulate import check_dataset, dataset_normal_equations, uniform_dt
from sysid.estimation.bounds import apply_bounds_file, default_bounds, parse_fraction
from sysid.estimation.fit import FitOptions, FitResult, fit_normal_equations, metrics_of
from sysid.model.robot import RobotSpec
from sysid.regressor.friction import DEFAULT_TERMS, FrictionModel
from sysid.regressor.normal_equations import NormalEquations
from sysid.regressor.regressor import Regressor
from sysid.signals.filtering import Preprocessing

__all__ = ["FitSettings", "identify", "expand_inputs", "sha256_of", "BLOCK_SAMPLES"]

#: Samples read from a log at a time: the fit's memory does not grow with the log's length.
BLOCK_SAMPLES = 50_000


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
        options: estimation settings (solver, weighting, consistency, regularisation).
        bounds: ``"30%"``-style fraction around nominal, or a path to a bounds file (YAML/JSON)
            applied over the 30 % default.
        friction: per-joint terms; a tuple of terms for every joint, or a dict joint -> terms.
        cutoff_hz, order, decimate, velocity, torque, trim_s: preprocessing overrides (None
            keeps the default for the dataset's rate, :meth:`Preprocessing.default_for`).
        chunk: kept samples per processing window (None: sized for ~40 MB of regressor);
            workers: processes (with ``scheduler="local"``: the local Dask cluster's).
        scheduler: None (this machine, ``workers`` processes), ``"local"`` (a Dask
            LocalCluster) or a Dask scheduler address (``tcp://host:8786``): where the
            windows are accumulated (:mod:`sysid.estimation.distributed`, the ``[dask]`` extra).
        source: what reads the inputs: None reads dataset MCAP files only; a
            :class:`sysid.acquisition.import_source.LogSource` also takes CSV logs and ROS 2
            bags directly (``chunks(path, n)`` and ``describe(path)``).
    """

    options: FitOptions = FitOptions()
    bounds: str = "30%"
    friction: tuple[str, ...] | dict[str, tuple[str, ...]] = DEFAULT_TERMS
    cutoff_hz: float | None = None
    order: int | None = None
    decimate: int | None = None
    velocity: str | None = None
    torque: str | None = None
    trim_s: float | None = None
    chunk: int | None = None
    workers: int = 1
    scheduler: str | None = None
    source: object | None = None

    def preprocessing(self, dt: float) -> Preprocessing:
        """The preprocessing for data sampled every dt [s]."""
        spec = Preprocessing.default_for(dt)
        overrides = {k: v for k, v in (("cutoff_hz", self.cutoff_hz), ("order", self.order),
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


def _regressor(robot: RobotSpec, friction) -> Regressor:
    if isinstance(friction, dict):
        model = FrictionModel.per_joint(robot.joints, friction)
    else:
        model = FrictionModel.uniform(robot.joints, friction)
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
    regressor = _regressor(robot, settings.friction)
    train_files = expand_inputs(train)
    validate_files = expand_inputs(validate) if validate else []
    if not train_files:
        raise InputError("no training dataset given; pass at least one .mcap file")

    with contextlib.ExitStack() as stack:
        executor = None
        if settings.scheduler is not None:
            from sysid.estimation.distributed import dask_executor

            executor = stack.enter_context(dask_executor(settings.scheduler, settings.workers))
        result, extra = _identify(robot, regressor, train_files, validate_files, settings, progress, executor)
    extra["accumulation"] = (executor.describe() if executor is not None
                             else {"backend": "local", "workers": settings.workers})
    return result, extra


def _identify(robot: RobotSpec, regressor: Regressor, train_files: list[Path], validate_files: list[Path],
              settings: FitSettings, progress, executor) -> tuple[FitResult, dict]:
    import itertools

    from sysid.dataset import iter_dataset_chunks

    def normal_equations(path: Path) -> tuple[NormalEquations, dict]:
        source = settings.source
        blocks = (source.chunks(path, BLOCK_SAMPLES) if source is not None  # type: ignore[attr-defined]
                  else iter_dataset_chunks(path, BLOCK_SAMPLES))  # bounded memory, however long the log
        first = next(blocks, None)
        if first is None or first.n_samples < 2:
            raise InputError(f"{path}: fewer than 2 samples; record longer")
        check_dataset(first, robot.joints, str(path))
        dt = uniform_dt(first.t, str(path))
        spec = settings.preprocessing(dt)
        report = None if progress is None else (lambda d, t: progress(path.name, d, t))
        counted = _Counter()
        ne = dataset_normal_equations(regressor, counted.wrap(itertools.chain([first], blocks)), spec, dt,
                                      settings.chunk, 1 if executor is not None else settings.workers, report,
                                      where=str(path), executor=executor)
        info = {"path": str(path), "sha256": sha256_of(path), "samples_raw": counted.samples,
                "samples_used": ne.n_samples, "preprocessing": spec.to_dict(dt),
                **(source.describe(path) if source is not None else {})}  # type: ignore[attr-defined]
        return ne, info

    total = None
    inputs = []
    for path in train_files:
        ne, info = normal_equations(path)
        total = ne if total is None else total + ne
        inputs.append(info)
    if settings.bounds.strip().endswith("%") or settings.bounds.replace(".", "", 1).isdigit():
        bounds = default_bounds(regressor.names, regressor.nominal(), parse_fraction(settings.bounds))
    else:
        bounds = apply_bounds_file(default_bounds(regressor.names, regressor.nominal(), 0.3), settings.bounds)
    result = fit_normal_equations(regressor, total, bounds, settings.options, base=regressor.base)
    validation = []
    validation_inputs = []
    for path in validate_files:
        ne, info = normal_equations(path)
        validation.append((str(path), metrics_of(ne, result.phi)))
        validation_inputs.append(info)
    result = replace(result, validation=tuple(validation))
    extra = {"inputs": inputs, "validation_inputs": validation_inputs,
             "preprocessing": inputs[0]["preprocessing"], "n_datasets": len(inputs)}
    return result, extra
