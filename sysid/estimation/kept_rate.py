"""The candidates' scoring passes filtered at the kept rate, not the log's.

With parallel filtering (:class:`~sysid.signals.filtering.Preprocessing` ``torque="parallel"``)
a pass evaluates the regressor at every sample of a window and sends its hundreds of columns
through the zero-phase low-pass (:func:`sysid.estimation.blockfilter.parallel_lowpass`): at
1 kHz that is most of a pass, and the cut-off and prior choice makes eight of them
(:mod:`sysid.estimation.option_choice`), the low cut-offs with seconds of filter margins. Yet a
decimating pass keeps one sample in ``decimate`` (200 Hz from 1 kHz), and a low cut-off passes
nothing near that rate's Nyquist frequency. So a scoring pass at a cut-off of at most
:data:`MAX_CUTOFF_FRACTION` of the kept rate (:func:`scoring_step`) runs the parallel filter at
the kept rate (:func:`kept_arrays_at`):

* the states are the fit's: positions filtered and differentiated at every sample;
* the rigid-body entries and the known armature torque (smooth functions of the states) are
  evaluated on the kept grid only, every ``decimate``-th sample;
* the torque and the friction entries (the Coulomb term switches between samples) pass an
  anti-aliasing low-pass at :data:`ANTI_ALIAS_FRACTION` of the kept rate at every sample first,
  then are taken on the grid;
* all of them then pass the same Butterworth, designed for the kept rate.

So the torque and every column meet the same filter, as parallel filtering requires
(``filt(τ) = filt(Y)·φ``), to the anti-aliasing filter's flatness over the band the cut-off
passes (1 − 1e-5 at 1.5 × the cut-off); what differs from the fit's pass is only how the filter
weighs frequencies near the cut-off, and the anti-aliased remainder of the torque's noise beyond
the kept rate's Nyquist frequency. The kept samples, the raw regressor the held-out torque is
predicted with and the raw target are the fit's. A higher cut-off is scored at the log's rate.
Measured against the log-rate scoring: the tests, and :data:`sysid.estimation.select.TIE_TOLERANCE`.
The fit of the chosen options is a log-rate pass, the one an explicit fit makes.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from sysid.errors import InputError
from sysid.estimation.blockfilter import parallel_lowpass
from sysid.regressor.regressor import Regressor
from sysid.signals.filtering import Preprocessing, edge_pad, lowpass
from sysid.signals.windows import Window, process_window

__all__ = ["ANTI_ALIAS_FRACTION", "MAX_CUTOFF_FRACTION", "kept_arrays_at", "scoring_step"]

#: The anti-aliasing low-pass's cut-off, as a fraction of the kept rate (order 4, zero phase).
ANTI_ALIAS_FRACTION = 0.4
#: Cut-offs scored at the kept rate, at most, as a fraction of it: the anti-aliasing filter's
#: power gain is above 1 − 1e-5 up to 1.5 × such a cut-off ((1.5 / 16 / 0.4)^8).
MAX_CUTOFF_FRACTION = 1.0 / 16.0


def scoring_step(spec: Preprocessing, dt: float) -> int:
    """The sample step of a scoring pass's parallel filter with ``spec`` on a log sampled every dt [s]:
    its decimation when the cut-off is at most :data:`MAX_CUTOFF_FRACTION` of the kept rate under
    parallel filtering, else 1 (the log's rate; direct and no filtering never filter the regressor)."""
    step = int(spec.decimate)
    if spec.torque != "parallel" or step == 1 or spec.cutoff_hz > MAX_CUTOFF_FRACTION / (dt * step):
        return 1
    return step


def kept_arrays_at(regressor: Regressor, t: np.ndarray, q: np.ndarray, dq: np.ndarray | None, tau: np.ndarray,
                   spec: Preprocessing, dt: float, window: Window, trim: int, step: int) -> tuple:
    """:func:`sysid.estimation.accumulate.kept_arrays` of a scoring pass, its filter at every
    ``step``-th sample (see the module).

    Args:
        regressor: the columns evaluated; t, q, dq, tau: the window's samples (W,), (W, n) [s, rad,
            rad/s, N·m]; spec: the preprocessing (``torque="parallel"``); dt: sample time [s];
            window, trim: as for ``kept_arrays``.
        step: a divisor of ``spec.decimate`` above 1 (:func:`scoring_step`).

    Returns:
        The same seven arrays as ``kept_arrays`` (M kept samples).

    Raises:
        InputError: ``step`` does not divide the decimation, or the torque is not filtered in parallel.
    """
    if step < 2 or spec.decimate % step or spec.torque != "parallel":
        raise InputError(f"kept_arrays_at: step {step} must divide the decimation {spec.decimate} (parallel "
                         "filtering); use kept_arrays for the log's rate")
    s = process_window(t, q, dq, tau, replace(spec, torque="none"), dt, window, trim)  # the fit's states, raw torque
    keep = s.keep
    phase = int(keep[0]) % step if len(keep) else 0
    grid = np.arange(phase, len(s.t), step)  # (G,): every kept sample is on it
    at = (keep - phase) // step  # the kept samples' places on the grid
    z = regressor.compact(s.q[grid], s.dq[grid], s.ddq[grid])  # (G, nnz)
    known = regressor.known_torque(s.ddq[grid])  # (G, n)
    z_raw, known_raw = z[at], known[at]
    entries, _ = regressor.friction_entries
    n = s.tau.shape[1]
    # the torque and the friction entries, anti-aliased at every sample, then on the grid
    alias = Preprocessing(cutoff_hz=ANTI_ALIAS_FRACTION / (dt * step), order=4)
    switching = np.hstack([s.tau_raw, regressor.friction_compact(s.q, s.dq, s.ddq)])
    smooth = lowpass(switching, alias, dt, edge_pad(alias, dt, window.keep_lo - window.lo,
                                                    window.hi - window.keep_hi))[grid]
    z[:, entries] = smooth[:, n:]
    coarse = replace(spec, decimate=spec.decimate // step)
    out = parallel_lowpass(np.hstack([z, known, smooth[:, :n]]), coarse, dt * step, at)
    nnz = z.shape[1]
    z_fit, known_fit, tau_fit = out[:, :nnz], out[:, nnz:nnz + n], out[:, nnz + n:]
    return z_fit, known_fit, tau_fit, z_raw, known_raw, s.tau_raw[keep], keep
