"""Chunked preprocessing that gives the same numbers as processing the whole record.

A long log does not fit in memory as regressors. It is cut into windows of ``chunk`` kept
samples, each extended by ``margin`` samples on both sides (the filter's settling length,
:func:`sysid.signals.filtering.settle_samples`); each window is filtered and differentiated on
its own and only its kept samples are used. Since the filter's impulse response has decayed
to 1e-12 within the margin, the kept samples equal those of filtering the whole record (a
test checks it), and windows are independent: they can run in parallel processes or on a
distributed engine.

Kept samples are global indices ``trim + k·decimate`` with ``trim <= index < N - trim``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sysid.errors import InputError
from sysid.signals.delay import delay_signal
from sysid.signals.filtering import Preprocessing, differentiate, edge_pad, lowpass, settle_samples

__all__ = ["RegressionSamples", "Window", "plan_windows", "process_window"]


@dataclass(frozen=True)
class Window:
    """One chunk of a record: samples ``[lo, hi)`` are read, ``[keep_lo, keep_hi)`` kept."""

    lo: int
    hi: int
    keep_lo: int
    keep_hi: int

    def __post_init__(self) -> None:
        if not (0 <= self.lo <= self.keep_lo < self.keep_hi <= self.hi):
            raise InputError(f"invalid window {self}")


@dataclass(frozen=True)
class RegressionSamples:
    """Preprocessed samples of one window, ready for the regressor.

    All arrays cover the whole window (margins included, so that the regressor can be
    filtered in parallel); ``keep`` selects the samples that count.

    Attributes:
        t: (W,) times [s].
        q: (W, n) filtered positions [rad].
        dq: (W, n) velocities [rad/s].
        ddq: (W, n) accelerations [rad/s²].
        tau: (W, n) torque to fit [N·m]: filtered unless ``spec.torque == "none"``.
        tau_raw: (W, n) the measured torque, unfiltered [N·m].
        keep: (M,) indices into the window of the kept (trimmed, decimated) samples.
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    tau: np.ndarray
    tau_raw: np.ndarray
    keep: np.ndarray

    def __post_init__(self) -> None:
        m = self.t.shape[0]
        for name in ("q", "dq", "ddq", "tau", "tau_raw"):
            if getattr(self, name).shape[0] != m:
                raise InputError(f"RegressionSamples.{name} has {getattr(self, name).shape[0]} rows, t has {m}")

    @property
    def n_samples(self) -> int:
        """Number of kept samples M."""
        return int(self.keep.shape[0])


def plan_windows(n_samples: int, dt: float, spec: Preprocessing, chunk: int = 20000) -> list[Window]:
    """Cut a record of ``n_samples`` into windows of at most ``chunk`` kept raw samples.

    Raises:
        InputError: the record is shorter than the trimmed edges.
    """
    trim = spec.trim_samples(dt)
    margin = settle_samples(spec, dt)
    first, last = trim, n_samples - trim
    if last - first < 2:
        raise InputError(
            f"record of {n_samples} samples is shorter than the {2 * trim} samples trimmed at its edges "
            f"({spec.trim_samples(dt) * dt:.3g} s each, the settling time of the {spec.cutoff_hz:g} Hz low-pass); "
            "record longer, or raise sysid fit --cutoff (a shorter settling time)"
        )
    chunk = max(int(chunk) - int(chunk) % spec.decimate, spec.decimate)
    windows = []
    for keep_lo in range(first, last, chunk):
        keep_hi = min(keep_lo + chunk, last)
        windows.append(Window(max(0, keep_lo - margin), min(n_samples, keep_hi + margin), keep_lo, keep_hi))
    return windows


def process_window(
    t: np.ndarray,
    q: np.ndarray,
    dq: np.ndarray | None,
    tau: np.ndarray,
    spec: Preprocessing,
    dt: float,
    window: Window,
    trim: int,
) -> RegressionSamples:
    """Filter, differentiate and decimate one window.

    Args:
        t: (W,) times [s] of the window's samples ``[lo, hi)``.
        q: (W, n) measured positions [rad].
        dq: (W, n) measured velocities [rad/s] (used when ``spec.velocity == "measured"``).
            With ``spec.delay_s``, q and dq are delayed by it first (the window's edge samples
            are held, within its margins).
        tau: (W, n) measured torque [N·m].
        spec: preprocessing settings.
        dt: sample time [s].
        window: which of the samples to keep.
        trim: the record's trim (first kept global index), for the decimation phase.
    """
    if spec.delay_s:  # the torque lags: the kinematics are delayed to meet it (the torque, and its noise, untouched)
        q = delay_signal(q, spec.delay_s / dt)
        dq = None if dq is None else delay_signal(dq, spec.delay_s / dt)
    pad = edge_pad(spec, dt, window.keep_lo - window.lo, window.hi - window.keep_hi)
    qf = lowpass(q, spec, dt, pad)
    if spec.velocity == "measured":
        if dq is None:
            raise InputError("velocity 'measured' needs measured velocities; use velocity 'differentiate'")
        dqf = lowpass(dq, spec, dt, pad)
    else:
        dqf = differentiate(qf, dt)
    ddqf = differentiate(dqf, dt)
    tau = np.asarray(tau, dtype=float)
    tauf = tau if spec.torque == "none" else lowpass(tau, spec, dt, pad)
    start = window.keep_lo + (-(window.keep_lo - trim)) % spec.decimate
    keep = np.arange(start, window.keep_hi, spec.decimate) - window.lo
    return RegressionSamples(np.asarray(t, dtype=float), qf, dqf, ddqf, tauf, tau, keep)
