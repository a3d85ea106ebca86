"""Starting and ending at rest: quintic blends around whole, unmodified periods of eq. 8.

Eq. 8 alone is not safe to send to a robot: at t = 0 the series has velocity Σ a_l and
acceleration Σ ω_f l b_l, and its position differs from the offset q_i0 where the robot waits.
The exported trajectory is therefore three pieces per joint:

1. ``[0, T_s]``: a quintic from rest at q_i0 (zero velocity and acceleration) to the exact
   state (q, q̇, q̈) of the series at series time 0;
2. ``[T_s, T_s + P·2π/ω_f]``: P whole periods of the series, unmodified, series time
   ``τ = t − T_s`` (``T_s`` is the *time offset of the unwindowed periods*);
3. ``[T_s + P·2π/ω_f, T_end]``: a quintic from that same state (whole periods end where they
   began) back to rest at q_i0.

Position, velocity and acceleration are continuous (C2) at both joins, because a quintic
matches three conditions at each end. The end blend is lengthened by less than one sample
period so that the last sample falls exactly at T_end, at rest, on the uniform time grid.
Every piece is linear in the coefficient vector ``[a, b, q0]`` of a joint, so
:func:`trajectory_basis` gives the whole trajectory as linear maps — the optimiser's
position, velocity and acceleration constraints are linear.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from sysid.errors import InputError
from sysid.excitation.fourier import fourier_basis

__all__ = ["Timing", "quintic_from_rest", "trajectory_basis", "MAX_RATE_HZ", "CHECK_STEP_S", "check_rows"]

#: Highest sample rate accepted [Hz] (DESIGN.md: any rate up to 1 kHz).
MAX_RATE_HZ: float = 1000.0

#: Longest step [s] of the grid the costly checks of a design run on (torque limits, clearance,
#: excitation quality, the optimiser's shrinking): every sample of a design at <= 100 Hz.
CHECK_STEP_S: float = 0.01
#: The check grid keeps at least this many samples per blend window and per period of the
#: highest harmonic: a smooth peak falls within (π/80)²/2 < 0.08 % of its height between them.
CHECK_SAMPLES_PER_FEATURE: int = 80


def quintic_from_rest(s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Shape functions of the quintic that leaves rest at s = 0 and reaches a state at s = 1.

    The quintic ``h(s) = Δ·H0(s) + V·H1(s) + A·H2(s)`` has ``h = h' = h'' = 0`` at s = 0 and
    ``h(1) = Δ, h'(1) = V, h''(1) = A`` (derivatives with respect to s).

    Args:
        s: (M,) normalised time in [0, 1].

    Returns:
        H, dH/ds, d²H/ds², each (M, 3): columns for Δ, V and A.
    """
    s = np.asarray(s, dtype=float).reshape(-1, 1)
    s2, s3 = s * s, s * s * s
    h = np.hstack([10 * s3 - 15 * s3 * s + 6 * s3 * s2,
                   -4 * s3 + 7 * s3 * s - 3 * s3 * s2,
                   0.5 * s3 - s3 * s + 0.5 * s3 * s2])
    dh = np.hstack([30 * s2 - 60 * s3 + 30 * s2 * s2,
                    -12 * s2 + 28 * s3 - 15 * s2 * s2,
                    1.5 * s2 - 4 * s3 + 2.5 * s2 * s2])
    ddh = np.hstack([60 * s - 180 * s2 + 120 * s3,
                     -24 * s + 84 * s2 - 60 * s3,
                     3 * s - 12 * s2 + 10 * s3])
    return h, dh, ddh


@dataclass(frozen=True)
class Timing:
    """The time layout of an exported trajectory.

    Attributes:
        omega_f: fundamental frequency ω_f [rad/s].
        periods: number P of whole periods of the series (>= 1).
        window_s: duration T_s of the start blend [s] (> 0); None means half a period, π/ω_f.
        rate: sample rate [Hz], at most :data:`MAX_RATE_HZ` (the paper's loop: 100 Hz).
        end_window_s: duration of the end blend [s]: ``window_s`` lengthened by less than one
            sample period so the last sample is at rest (derived).
        n_samples: number of samples, first at t = 0 and last at the end (derived).
    """

    omega_f: float
    periods: int
    window_s: float | None = None
    rate: float = 100.0
    end_window_s: float = field(init=False)
    n_samples: int = field(init=False)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.omega_f) and self.omega_f > 0.0):
            raise InputError(f"omega_f must be a finite frequency > 0 rad/s, got {self.omega_f!r}; "
                             "pass e.g. --omega-f 1.57")
        if int(self.periods) != self.periods or self.periods < 1:
            raise InputError(f"periods must be a whole number >= 1, got {self.periods!r}; pass e.g. --periods 5")
        if not (math.isfinite(self.rate) and 0.0 < self.rate <= MAX_RATE_HZ):
            raise InputError(f"rate must be in (0, {MAX_RATE_HZ:g}] Hz, got {self.rate!r}; pass e.g. --rate 100")
        window = math.pi / self.omega_f if self.window_s is None else float(self.window_s)
        if not (math.isfinite(window) and window > 0.0):
            raise InputError(f"window must be a duration > 0 s, got {self.window_s!r}; pass e.g. --window 2")
        if window * self.rate < 4:
            raise InputError(f"window of {window:g} s holds fewer than 4 samples at {self.rate:g} Hz; "
                             "lengthen --window")
        core = window + int(self.periods) * 2.0 * math.pi / self.omega_f
        last = math.ceil(round((core + window) * self.rate, 9))
        object.__setattr__(self, "periods", int(self.periods))
        object.__setattr__(self, "window_s", window)
        object.__setattr__(self, "rate", float(self.rate))
        object.__setattr__(self, "end_window_s", last / self.rate - core)
        object.__setattr__(self, "n_samples", last + 1)

    @property
    def period(self) -> float:
        """Period of the series 2π/ω_f [s]."""
        return 2.0 * math.pi / self.omega_f

    @property
    def series_offset(self) -> float:
        """Time [s] at which the unwindowed periods start (series time 0)."""
        return float(self.window_s)

    @property
    def series_end(self) -> float:
        """Time [s] at which the unwindowed periods end and the end blend starts."""
        return self.series_offset + self.periods * self.period

    @property
    def duration(self) -> float:
        """Total duration [s], start of the first sample to the last."""
        return (self.n_samples - 1) / self.rate

    def times(self) -> np.ndarray:
        """The uniform sample times ``k / rate`` [s], shape (n_samples,)."""
        return np.arange(self.n_samples) / self.rate

    def to_dict(self) -> dict:
        """JSON-friendly description of the window."""
        return {"type": "quintic", "start_s": self.series_offset, "end_s": self.end_window_s,
                "series_offset_s": self.series_offset, "series_end_s": self.series_end,
                "periods": self.periods, "rate_hz": self.rate, "duration_s": self.duration,
                "continuity": "C2 (position, velocity, acceleration)"}


def trajectory_basis(timing: Timing, n_harmonics: int, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The windowed trajectory at times t as linear maps of a joint's ``[a, b, q0]``.

    Args:
        timing: the time layout.
        n_harmonics: N.
        t: (M,) times in [0, timing.duration] [s].

    Returns:
        Bq, Bdq, Bddq, each (M, 2N + 1): ``q(t) = Bq @ c`` [rad], ``dq = Bdq @ c`` [rad/s],
        ``ddq = Bddq @ c`` [rad/s²] for the coefficient vector c of one joint.
    """
    t = np.asarray(t, dtype=float).reshape(-1)
    if t.size and (t.min() < -1e-12 or t.max() > timing.duration + 1e-9):
        raise InputError(f"times must lie in [0, {timing.duration:g}] s, got [{t.min():g}, {t.max():g}]")
    n_cols = 2 * n_harmonics + 1
    bq, bdq, bddq = (np.zeros((t.size, n_cols)) for _ in range(3))
    start, end = timing.series_offset, timing.series_end
    series = (t >= start) & (t <= end)
    bq[series], bdq[series], bddq[series] = fourier_basis(t[series] - start, timing.omega_f, n_harmonics)

    # state of the series at series time 0 (= at the end of whole periods), per unit coefficient
    z_q, z_dq, z_ddq = (row[0] for row in fourier_basis(np.zeros(1), timing.omega_f, n_harmonics))
    delta = z_q.copy()
    delta[-1] = 0.0  # q_series(0) - q0
    offset = np.zeros(n_cols)
    offset[-1] = 1.0
    for mask, duration, r, sign in (
        (t < start, timing.series_offset, t, 1.0),
        (t > end, timing.end_window_s, timing.duration - t, -1.0),
    ):
        if not mask.any():
            continue
        h, dh, ddh = quintic_from_rest(np.clip(r[mask] / duration, 0.0, 1.0))
        # boundary conditions with respect to r: value Δ, slope sign·v·T, curvature a·T²
        rows = np.vstack([delta, sign * z_dq * duration, z_ddq * duration**2])  # (3, n_cols)
        bq[mask] = h @ rows + offset
        bdq[mask] = sign * (dh @ rows) / duration  # dr/dt = sign
        bddq[mask] = (ddh @ rows) / duration**2
    return bq, bdq, bddq


def check_rows(timing: Timing, n_harmonics: int) -> np.ndarray | None:
    """The output samples a design's costly checks run on, or None for every sample.

    A design is the continuous windowed series; its output rate only says where it is sampled.
    Limits of position, velocity and acceleration are checked at every output sample (cheap),
    torque, clearance and the excitation's quality on every ``k``-th one (and the last), the
    stride ``k`` making the step at most :data:`CHECK_STEP_S` and keeping
    :data:`CHECK_SAMPLES_PER_FEATURE` samples per blend window and per period of harmonic N.
    At 100 Hz and below (the paper's loop) that is every sample; at 1 kHz, one in ten.

    Args:
        timing: the time layout (rate, windows, ω_f).
        n_harmonics: N, the highest harmonic of the series.

    Returns:
        Increasing sample indices into ``timing.times()`` (first and last included), or None.
    """
    shortest = min(timing.series_offset, timing.end_window_s, 2.0 * math.pi / (timing.omega_f * n_harmonics))
    step = min(CHECK_STEP_S, shortest / CHECK_SAMPLES_PER_FEATURE)
    stride = int(math.floor(step * timing.rate + 1e-9))
    if stride <= 1:
        return None
    rows = np.arange(0, timing.n_samples, stride)
    return rows if rows[-1] == timing.n_samples - 1 else np.append(rows, timing.n_samples - 1)
