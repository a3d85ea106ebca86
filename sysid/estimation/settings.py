"""What a user chooses for ``sysid fit``: :class:`FitSettings` (validated, frozen)."""

from __future__ import annotations

from dataclasses import dataclass, replace

from sysid.errors import InputError
from sysid.estimation.fit import MAX_PRIOR, FitOptions
from sysid.regressor.friction import DEFAULT_STRIBECK_VELOCITY, DEFAULT_TERMS
from sysid.signals.filtering import Preprocessing

__all__ = ["FitSettings"]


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
        prior_metric: ``"auto"`` (default: the Euclidean prior, or the entropic one with its
            cut-off and weight chosen together where the training data move a joint one way
            only, :mod:`sysid.estimation.entropic_choice`), ``"euclidean"`` or ``"entropic"``.
            ``options.prior_metric = "entropic"`` means ``"entropic"``.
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
        delay: the torque channel's delay behind the kinematics: ``"auto"`` (default: chosen by
            cross-validation, kept only when it beats none on every held-out fold,
            :mod:`sysid.estimation.delay_choice`), ``"off"`` (none) or seconds [s].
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
    delay: float | str = "auto"
    prior_metric: str = "auto"

    def __post_init__(self) -> None:
        from sysid.estimation.delay_choice import parse_delay
        from sysid.estimation.entropic_choice import METRICS

        if self.prior_metric not in METRICS:
            raise InputError(f"--prior-metric must be one of {', '.join(METRICS)}, got {self.prior_metric!r}")
        if self.options.prior_metric == "entropic" and self.prior_metric == "euclidean":
            raise InputError("prior metric: the options say entropic and the settings euclidean; give one of them")
        if self.options.prior_metric == "entropic":
            object.__setattr__(self, "prior_metric", "entropic")
        elif self.prior_metric == "entropic":
            object.__setattr__(self, "options", replace(self.options, prior_metric="entropic"))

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
