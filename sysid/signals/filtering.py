"""Zero-phase low-pass filtering and differentiation of joint signals.

The EveR6 paper differentiates measured joint angles to get q̇ and q̈ and warns that this
amplifies noise (§III-A). sysid low-pass filters position and torque with the same
Butterworth filter run forward and backward (zero phase, so filtered torque and filtered
states stay aligned; by default the regressor columns pass through the filter too, "parallel
filtering"), differentiates the filtered position by central differences, trims the
edges where the filter has not settled, and optionally decimates.

Defaults (:meth:`Preprocessing.default_for`). The excitation itself reaches a few hertz (the
paper's 5 harmonics of 1.57 rad/s end at 1.25 Hz), but the arm's acceleration has faster
content where friction reverses, which a low cut-off smooths away and leaves as model error;
with encoders as fine as a geared motor's, little filtering is needed for the states, and
parallel filtering keeps the regression consistent whatever the cut-off. Measured on ever6
(paper preset, 100 Hz, default noise): validation RMSE 0.095 / 0.086 / 0.085 N·m for
cut-offs of 10 / 20 / 40 Hz against a noise floor of 0.084 N·m.

======== ================ ===== ========== ==================================
rate     cut-off          order decimate   kept rate
======== ================ ===== ========== ==================================
100 Hz   20 Hz            4     1          100 Hz (the paper's 10 ms)
1 kHz    40 Hz            4     5          200 Hz
other    min(40, fs/5)    4     fs // 200  about 200 Hz, at least 1
======== ================ ===== ========== ==================================

Every setting, and how many samples were trimmed, goes into params.json.
"""

from __future__ import annotations

import functools
import math
from dataclasses import asdict, dataclass

import numpy as np

from sysid.errors import InputError
from sysid.signals.delay import MAX_DELAY_S
from sysid.signals.iir import butter_lowpass_sos, cached_filter, sos_poles

__all__ = ["MAX_DECIMATE", "MAX_SETTLE_SAMPLES", "TRIM_RESIDUAL", "Preprocessing", "edge_pad", "lowpass", "differentiate", "noise_pass_fraction",
           "settle_samples"]

#: Samples per block of :func:`lowpass`'s block recursion (:mod:`sysid.signals.iir`): as fast as
#: scipy's ``sosfiltfilt`` from a dozen columns on (200k × 12 samples: 0.051 s against 0.056 s).
_LOWPASS_BLOCK = 32


@dataclass(frozen=True)
class Preprocessing:
    """How raw samples become regression samples.

    Attributes:
        cutoff_hz: Butterworth cut-off frequency [Hz] (> 0, below Nyquist).
        order: Butterworth order (1..10); run forward and backward, so the effective order doubles.
        decimate: keep every k-th sample after filtering (>= 1).
        velocity: ``"differentiate"`` (q̇ from the filtered position, the paper's way) or
            ``"measured"`` (the filtered measured velocity; q̈ from it).
        trim_s: seconds dropped at each end of a record, where the filter has not settled;
            None means :func:`settle_samples` of the filter.
        torque: how the torque is filtered. ``"parallel"`` (default): the torque AND every
            regressor column pass through the same filter, so ``filt(τ) = filt(Y)·φ`` holds
            exactly even where the Coulomb term switches sign faster than the filter;
            ``"direct"``: the torque is filtered, the regressor is not (the paper's way; it
            biases the fit near velocity reversals); ``"none"``: the raw torque is fitted.
        delay_s: delay [s] of the torque channel behind the kinematics, |delay| <= 0.1 s (0:
            none): positions and velocities are delayed by it before filtering
            (:mod:`sysid.signals.delay`), so the regressor at ``q(t − delay)`` meets the torque at t.
    """

    cutoff_hz: float
    order: int = 4
    decimate: int = 1
    velocity: str = "differentiate"
    trim_s: float | None = None
    torque: str = "parallel"
    delay_s: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.cutoff_hz) and self.cutoff_hz > 0):
            raise InputError(f"filter cut-off must be a positive frequency in Hz, got {self.cutoff_hz!r}")
        if not (1 <= int(self.order) <= 10):
            raise InputError(f"filter order must be 1..10, got {self.order!r}")
        if isinstance(self.decimate, bool) or not (1 <= self.decimate <= MAX_DECIMATE) or \
                int(self.decimate) != self.decimate:
            raise InputError(f"decimation factor must be an integer in 1..{MAX_DECIMATE}, got "
                             f"{str(self.decimate)[:24]}; e.g. --decimate 2")
        if self.velocity not in ("differentiate", "measured"):
            raise InputError(f"velocity must be 'differentiate' or 'measured', got {self.velocity!r}")
        if self.torque not in ("parallel", "direct", "none"):
            raise InputError(f"torque filtering must be parallel, direct or none, got {self.torque!r}")
        if self.trim_s is not None and not (self.trim_s >= 0):
            raise InputError(f"trim must be >= 0 s, got {self.trim_s!r}")
        if isinstance(self.delay_s, bool) or not (isinstance(self.delay_s, (int, float)) and
                                                  abs(self.delay_s) <= MAX_DELAY_S):
            raise InputError(f"--delay: expected a delay of at most {MAX_DELAY_S:g} s either way, got {str(self.delay_s)[:24]}; "
                             "use e.g. --delay 0.002, auto or off")

    @classmethod
    def default_for(cls, dt: float) -> Preprocessing:
        """The documented defaults for a sample time dt [s]."""
        fs = 1.0 / dt
        if abs(fs - 100.0) < 1e-6:
            return cls(cutoff_hz=20.0, order=4, decimate=1)
        if abs(fs - 1000.0) < 1e-3:
            return cls(cutoff_hz=40.0, order=4, decimate=5)
        return cls(cutoff_hz=min(40.0, fs / 5.0), order=4, decimate=max(1, int(fs // 200)))

    def check_rate(self, dt: float) -> None:
        """Raise :class:`InputError` when the cut-off is not below the Nyquist frequency of dt [s]."""
        nyquist = 0.5 / dt
        if self.cutoff_hz >= 0.9 * nyquist:
            raise InputError(
                f"filter cut-off {self.cutoff_hz:g} Hz is not below 0.9 x Nyquist ({0.9 * nyquist:g} Hz) of the "
                f"{1 / dt:g} Hz data; choose --cutoff below {0.9 * nyquist:g}"
            )

    def trim_samples(self, dt: float) -> int:
        """Samples dropped at each end of a record: where the filter's transient is above
        :data:`TRIM_RESIDUAL` of its impulse response (unless ``trim_s`` is given)."""
        if self.trim_s is not None:
            return int(math.ceil(self.trim_s / dt - 1e-9))
        return settle_samples(self, dt, residual=TRIM_RESIDUAL)

    def to_dict(self, dt: float | None = None) -> dict:
        """JSON-friendly settings; with dt, also the derived sample counts."""
        out = asdict(self)
        out["filter"] = f"butterworth order {self.order}, zero-phase (sosfiltfilt)"
        if dt is not None:
            out["trim_samples_each_end"] = self.trim_samples(dt)
            out["settle_samples"] = settle_samples(self, dt)
            out["sample_time_s"] = dt
            out["regression_sample_time_s"] = dt * self.decimate
        return out


#: Residual of the filter's impulse response at a record's trimmed edges (the odd extension beyond them
#: lasts a 1e-3 decay too, :data:`sysid.signals.iir.PAD_RESIDUAL`). A 1e-6 trim made the noise-free MuJoCo
#: UR5 at 1 kHz 0.36x the truth's error (0.67x with this trim and that padding) but cost the Kinova
#: Gen3's short real logs (2-5 s) their data: held-out 34.0 % (current) and 22.4 % (torque sensors)
#: against 30.1 % and 20.4 %.
TRIM_RESIDUAL = 1e-3
#: The largest decimation factor (one regression sample per this many samples).
MAX_DECIMATE = 1000
#: Beyond this many samples for the filter to settle, a cut-off is refused (too low for the rate).
MAX_SETTLE_SAMPLES = 10**8


def _sos(spec: Preprocessing, dt: float) -> np.ndarray:
    spec.check_rate(dt)
    return _designed(int(spec.order), float(spec.cutoff_hz), float(dt)).copy()


@functools.lru_cache(maxsize=64)
def _designed(order: int, cutoff_hz: float, dt: float) -> np.ndarray:
    """The sections of one Butterworth, designed once per process (a pass filters with a few
    designs many times: each design and its poles' roots cost ~0.3 ms)."""
    return butter_lowpass_sos(order, cutoff_hz, 1.0 / dt)


@functools.lru_cache(maxsize=64)
def _slowest_pole(order: int, cutoff_hz: float, dt: float) -> float:
    return float(np.max(np.abs(sos_poles(_designed(order, cutoff_hz, dt)))))


def settle_samples(spec: Preprocessing, dt: float, residual: float = 1e-12) -> int:
    """Samples after which the filter's impulse response has decayed below ``residual``.

    Computed from the slowest pole of the discrete filter: a window that extends this many
    samples beyond the samples it keeps gives the same filtered values as the whole record,
    to ``residual`` relative (used for chunked processing).
    """
    spec.check_rate(dt)
    radius = _slowest_pole(int(spec.order), float(spec.cutoff_hz), float(dt))
    samples = math.log(residual) / math.log(radius) if radius < 1.0 else math.inf
    if not samples <= MAX_SETTLE_SAMPLES:  # a cut-off so low the filter never settles within any log
        raise InputError(f"filter cut-off {spec.cutoff_hz:.3g} Hz is too low for {1 / dt:g} Hz data: the filter "
                         f"would take more than {MAX_SETTLE_SAMPLES:.0e} samples to settle; choose --cutoff above "
                         f"{1e4 / (dt * MAX_SETTLE_SAMPLES):.3g} Hz")
    return int(math.ceil(samples)) + 1


def noise_pass_fraction(spec: Preprocessing, dt: float, points: int = 4096) -> float:
    """The fraction of white noise's variance the zero-phase low-pass keeps.

    The forward-backward filter's power gain is ``|H(e^{jω})|⁴``; for white noise its mean over
    ``[0, π]`` is the kept fraction (0.36 for the 4th-order filter at 20 Hz on 100 Hz data).
    The fit uses it to tell the sensor noise from the model's error: the filter removes
    ``1 − fraction`` of the noise and nothing of the band the motion lives in.

    Args:
        spec: filter settings; dt: sample time [s]; points: frequency grid size (midpoints).
    """
    sos = _sos(spec, dt)
    z = np.exp(-1j * np.pi * (np.arange(points) + 0.5) / points)  # z^-1 on the unit circle
    gain = np.ones(points)
    for b0, b1, b2, _, a1, a2 in sos:
        gain *= np.abs((b0 + b1 * z + b2 * z * z) / (1.0 + a1 * z + a2 * z * z)) ** 2
    return float(np.mean(gain**2))


def lowpass(x: np.ndarray, spec: Preprocessing, dt: float, pad: int | None = None) -> np.ndarray:
    """Zero-phase Butterworth low-pass along axis 0.

    Args:
        x: (N, ...) samples.
        spec: filter settings.
        dt: sample time [s].
        pad: the odd extension's length at each end (None: the filter's decay to
            :data:`sysid.signals.iir.PAD_RESIDUAL`, what a record's own edges need; see :func:`edge_pad`).

    Returns:
        Filtered samples, same shape. Records too short for the filter's padding raise
        :class:`InputError`.
    """
    x = np.asarray(x, dtype=float)
    bf = cached_filter(_sos(spec, dt), _LOWPASS_BLOCK)
    if x.shape[0] <= bf.min_padlen:
        raise InputError(f"{x.shape[0]} samples are too few to filter (need more than {bf.min_padlen}); record longer")
    return bf.filtfilt(x.reshape(x.shape[0], -1), pad=pad).reshape(x.shape)


def edge_pad(spec: Preprocessing, dt: float, front: int, back: int) -> int | None:
    """The odd extension a window needs: None (the long one, :func:`lowpass`'s default) when a kept
    sample lies within a 1e-6 settling of the window's edge (a record's own edge, trimmed at
    :data:`TRIM_RESIDUAL`), else ``sosfiltfilt``'s short default: beyond such margins the
    extension's transient is below 1e-6 at every kept sample whatever its length, so an interior
    window of a chunked record costs no padding.

    Args:
        front, back: samples between the window's edges and its first and last kept sample.
    """
    if min(front, back) < settle_samples(spec, dt, residual=1e-6):
        return None
    return cached_filter(_sos(spec, dt), _LOWPASS_BLOCK).min_padlen


def differentiate(x: np.ndarray, dt: float) -> np.ndarray:
    """Time derivative along axis 0 by second-order central differences [unit/s]."""
    return np.gradient(np.asarray(x, dtype=float), dt, axis=0, edge_order=2)
