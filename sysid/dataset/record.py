"""The :class:`Dataset` record: one recorded or simulated run, with joint names and metadata.

A dataset is what ``sysid record`` and ``sysid import`` produce and ``sysid fit`` consumes.
Samples run along axis 0; joints along axis 1, in the order of ``names``. Units are SI:
t [s], q [rad], dq [rad/s], current [A], tau [N·m] (the motor-side joint torque N·K·I,
DESIGN.md eq. 6).

Timestamps are canonical at nanosecond resolution: ``t`` is stored as
``round(t * 1e9) / 1e9`` (:func:`canonical_time`), which is exactly what the MCAP files hold
(integer nanoseconds), so writing and reading a dataset reproduces ``t`` bit for bit. ``t`` is
seconds since the start of the run, in [0, 2**31) s (the int32 seconds of a ROS 2 stamp).

Loading a dataset never needs a robot model; this module imports no model code.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from sysid.errors import DatasetError, JointMismatchError
from sysid.median import median

__all__ = ["Dataset", "OPTIONAL_CHANNELS", "canonical_time", "time_to_ns"]

OPTIONAL_CHANNELS: tuple[str, ...] = ("q_ref", "dq_ref", "tau_ext_true", "tau_motor_true", "tau_ext_est",
                                      "tau_sensor")
"""Per-joint channels a dataset may lack (None): reference trajectory, simulated truth, the
external torque estimated by an observer replay, and a measured joint-torque sensor."""

_REQUIRED_CHANNELS: tuple[str, ...] = ("q", "dq", "current", "tau")
_T_MAX = float(2**31)


def time_to_ns(t: np.ndarray) -> np.ndarray:
    """Convert times to integer nanoseconds.

    Args:
        t: (N,) times [s], in [0, 2**31).

    Returns:
        (N,) int64 times [ns], ``round(t * 1e9)``.
    """
    return np.round(np.asarray(t, dtype=np.float64) * 1e9).astype(np.int64)


def canonical_time(t: np.ndarray) -> np.ndarray:
    """Round times to the nanosecond grid the MCAP files store.

    Args:
        t: (N,) times [s].

    Returns:
        (N,) float64 times [s], ``round(t * 1e9) / 1e9``; ``time_to_ns`` of the result gives
        back the same integers, so an MCAP round trip is exact.
    """
    return time_to_ns(t) / 1e9


def _as_float_array(name: str, value: Any, shape: tuple[int, ...]) -> np.ndarray:
    """Check shape, dtype and finiteness of one channel; return a read-only float64 copy."""
    arr = np.asarray(value)
    if arr.dtype.kind not in "fiu" or arr.dtype == np.float16:
        raise DatasetError(
            f"{name}: expected real float64 values, got dtype {arr.dtype}; "
            "convert with np.asarray(x, dtype=float)"
        )
    if arr.shape != shape:
        raise DatasetError(
            f"{name}: expected shape {shape} (samples, joints), got {arr.shape}; "
            "give one row per sample of t and one column per joint name"
        )
    arr = np.array(arr, dtype=np.float64, copy=True)
    bad = ~np.isfinite(arr)
    if bad.any():
        where = np.argwhere(bad)[0]
        pos = f"row {where[0]}" + (f", column {where[1]}" if arr.ndim == 2 else "")
        raise DatasetError(
            f"{name}: expected finite values, got {arr[tuple(where)]} at {pos}; "
            "drop or repair the non-finite samples before building the dataset"
        )
    arr.setflags(write=False)
    return arr


def _canonical_metadata(metadata: Any) -> dict[str, Any]:
    """Return a JSON-canonical deep copy of the metadata (tuples become lists, ...)."""
    if not isinstance(metadata, dict):
        raise DatasetError(
            f"metadata: expected a dict, got {type(metadata).__name__}; pass a JSON object"
        )
    try:
        return json.loads(json.dumps(metadata, allow_nan=False))
    except (TypeError, ValueError) as exc:
        raise DatasetError(
            f"metadata: expected JSON-serialisable values (no NaN/inf), got an error: {exc}; "
            "convert arrays with .tolist() and paths with str()"
        ) from None


@dataclass(frozen=True, eq=False)
class Dataset:
    """One run: time series of joint states, motor currents and torques.

    Attributes:
        t: (N,) float64 time [s] since the start of the run, strictly increasing, canonical
            at nanosecond resolution (see module docstring).
        q: (N, n) joint positions [rad].
        dq: (N, n) joint velocities [rad/s].
        current: (N, n) motor currents [A] (the raw measurement).
        tau: (N, n) motor-side joint torque N·K·I [N·m].
        names: n unique joint names; column j of every array belongs to ``names[j]``.
        metadata: JSON object (robot, motor spec, sample time, source, seed, ...); stored as
            its JSON-canonical copy.
        q_ref: (N, n) commanded positions [rad] or None.
        dq_ref: (N, n) commanded velocities [rad/s] or None.
        tau_ext_true: (N, n) true external torque [N·m] (simulated runs) or None.
        tau_motor_true: (N, n) true motor torque [N·m] (simulated runs) or None.
        tau_ext_est: (N, n) external torque estimated by an observer replay [N·m] or None.
        tau_sensor: (N, n) joint torque measured by link-side torque sensors [N·m] or None
            (``sysid import --joint-torque``; the sensor method of ``--drive-gains``).

    Arrays are read-only float64 copies. ``==`` compares identity; compare the arrays.

    Raises:
        DatasetError: on wrong shapes, non-real or non-finite values, a time axis that is not
            strictly increasing or out of range, duplicate names or non-JSON metadata.
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    current: np.ndarray
    tau: np.ndarray
    names: tuple[str, ...]
    metadata: dict[str, Any] = field(default_factory=dict)
    q_ref: np.ndarray | None = None
    dq_ref: np.ndarray | None = None
    tau_ext_true: np.ndarray | None = None
    tau_motor_true: np.ndarray | None = None
    tau_ext_est: np.ndarray | None = None
    tau_sensor: np.ndarray | None = None

    def __post_init__(self) -> None:
        names = self.names
        if isinstance(names, str) or not all(isinstance(x, str) and x for x in names):
            raise DatasetError(
                f"names: expected a sequence of non-empty joint-name strings, got {names!r}; "
                "pass e.g. ('joint1', 'joint2')"
            )
        names = tuple(names)
        dup = sorted({x for x in names if names.count(x) > 1})
        if dup:
            raise DatasetError(f"names: expected unique joint names, got duplicates {dup}; rename them")
        if not names:
            raise DatasetError("names: expected at least one joint, got none; name the joints")
        object.__setattr__(self, "names", names)
        t = np.asarray(self.t)
        if t.ndim != 1 or t.shape[0] < 1:
            raise DatasetError(
                f"t: expected shape (N,) with N >= 1 samples, got {t.shape}; pass a 1-D time vector"
            )
        t = _as_float_array("t", t, t.shape)
        if t[0] < 0.0 or t[-1] >= _T_MAX:
            raise DatasetError(
                f"t: expected seconds since the start of the run in [0, 2**31), got "
                f"[{t[0]}, {t[-1]}]; subtract the start time (keep it in metadata)"
            )
        tc = canonical_time(t)
        steps = np.diff(tc)
        if (steps <= 0).any():
            i = int(np.argmax(steps <= 0))
            raise DatasetError(
                f"t: expected strictly increasing times (1 ns resolution), got t[{i}]={float(t[i])!r} "
                f"then t[{i + 1}]={float(t[i + 1])!r}; sort the samples and drop duplicates"
            )
        if not np.array_equal(canonical_time(tc), tc):  # never seen in [0, 2**31) s
            raise DatasetError(
                "t: expected times that survive the nanosecond round trip, got some that do "
                "not; subtract the start time so t starts near 0"
            )
        tc.setflags(write=False)
        object.__setattr__(self, "t", tc)
        shape = (tc.shape[0], len(names))
        for name in _REQUIRED_CHANNELS:
            object.__setattr__(self, name, _as_float_array(name, getattr(self, name), shape))
        for name in OPTIONAL_CHANNELS:
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, _as_float_array(name, value, shape))
        object.__setattr__(self, "metadata", _canonical_metadata(self.metadata))

    @property
    def n_samples(self) -> int:
        """Number of samples N."""
        return int(self.t.shape[0])

    @property
    def n_joints(self) -> int:
        """Number of joints n."""
        return len(self.names)

    @property
    def dt(self) -> float:
        """Median sample step [s]; 0.0 for a single sample."""
        return median(np.diff(self.t)) if self.n_samples > 1 else 0.0

    @property
    def duration(self) -> float:
        """``t[-1] - t[0]`` [s]."""
        return float(self.t[-1] - self.t[0])

    @property
    def channels(self) -> tuple[str, ...]:
        """Names of the per-joint arrays present: q, dq, current, tau, then optional ones."""
        return _REQUIRED_CHANNELS + tuple(c for c in OPTIONAL_CHANNELS if getattr(self, c) is not None)

    def select(self, names: Sequence[str]) -> Dataset:
        """Keep the given joints, in the given order.

        Args:
            names: joint names, a subset of ``self.names`` (any order).

        Returns:
            A dataset whose arrays have one column per given name.

        Raises:
            JointMismatchError: some names are not in this dataset.
        """
        names = (names,) if isinstance(names, str) else tuple(names)
        missing = [x for x in names if x not in self.names]
        if missing:
            raise JointMismatchError(
                f"select: joints {missing} are not in the dataset, which has {list(self.names)}; "
                "use names from the dataset (check the robot's joint names)"
            )
        cols = [self.names.index(x) for x in names]
        arrays = {c: getattr(self, c)[:, cols] for c in self.channels}
        return replace(self, names=names, **arrays)

    def slice_time(self, start: float | None = None, stop: float | None = None) -> Dataset:
        """Keep the samples with ``start <= t < stop``.

        Args:
            start: first time kept [s]; None for the beginning.
            stop: end of the window [s], exclusive; None for the end.

        Returns:
            The sub-dataset.

        Raises:
            DatasetError: the window holds no sample.
        """
        keep = np.ones(self.n_samples, dtype=bool)
        if start is not None:
            keep &= self.t >= start
        if stop is not None:
            keep &= self.t < stop
        if not keep.any():
            raise DatasetError(
                f"slice_time: expected a window holding samples, got [{start}, {stop}) but the "
                f"data spans [{self.t[0]}, {self.t[-1]}] s; widen the window"
            )
        arrays = {c: getattr(self, c)[keep] for c in self.channels}
        return replace(self, t=self.t[keep], **arrays)

    def slice_rows(self, start: int, stop: int) -> Dataset:
        """Samples ``start:stop`` (every channel present), e.g. blocks of an imported log."""
        arrays = {c: getattr(self, c)[start:stop] for c in self.channels}
        return replace(self, t=self.t[start:stop], **arrays)

    def with_metadata(self, **entries: Any) -> Dataset:
        """Return a copy whose metadata is updated with ``entries`` (JSON values)."""
        return replace(self, metadata={**self.metadata, **entries})

    def summary(self) -> dict[str, Any]:
        """A JSON-ready summary: samples, joints, dt [s], duration [s], channels."""
        return {
            "n_samples": self.n_samples,
            "joints": list(self.names),
            "dt": self.dt,
            "duration": self.duration,
            "channels": list(self.channels),
        }

