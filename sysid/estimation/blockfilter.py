"""The zero-phase low-pass of :func:`sysid.signals.lowpass` for many columns, at kept samples only.

Parallel filtering sends every regressor column through the torque's filter: hundreds of
columns per sample. :class:`sysid.signals.iir.SosFilter` runs the cascade as a block
recursion (BLAS products over all columns at once, ~5 ns per column and sample for ever6's
310 columns, where a scalar recursion per column costs ~20 ns). Here its blocks are a
multiple of the decimation step, so the backward pass evaluates only the kept samples; the
output equals ``lowpass`` to rounding (relative 1e-13, a test checks it).

Columns go through the filter in groups of at most :data:`GROUP_ELEMENTS` samples × columns:
the forward pass's output spans the whole window (plus its padding), so for all 310 columns of
a 28 000-sample window (a 2 Hz cut-off's margins at 1 kHz) it was another 70 MB beside the
regressor itself; a group of 64 needs 14 MB. A short window takes every column in one group
(the Python loops of a pass run once, not once per 64 columns: 30 % of a 3000-sample pass of
202 columns). Groups are multiples of :data:`COLUMN_GROUP` wide and start on that grid, so
each column meets the BLAS kernels at the same alignment as in one product over all columns
and the numbers are the same bits (checked by a test; a group starting off that grid rounds
differently, at 1e-12 relative).
"""

from __future__ import annotations

import functools

import numpy as np

from sysid.signals.filtering import Preprocessing, edge_pad, lowpass
from sysid.signals.iir import SosFilter

__all__ = ["COLUMN_GROUP", "GROUP_ELEMENTS", "parallel_lowpass"]

#: Column groups are multiples of this wide (a multiple of every BLAS kernel's column unrolling).
COLUMN_GROUP = 64
#: Samples × columns of one group's forward pass, at most (14 MB; one group is never narrower than COLUMN_GROUP).
GROUP_ELEMENTS = 28_000 * COLUMN_GROUP


@functools.lru_cache(maxsize=16)
def _block_filter(spec: Preprocessing, dt: float) -> SosFilter:
    from sysid.signals.filtering import _sos  # the very sections lowpass uses

    step = int(spec.decimate)
    return SosFilter.build(_sos(spec, dt), step * max(1, -(-16 // step)))


def parallel_lowpass(x: np.ndarray, spec: Preprocessing, dt: float, keep: np.ndarray | None = None) -> np.ndarray:
    """:func:`sysid.signals.lowpass` along axis 0 (same numbers to rounding), optionally only at ``keep``.

    Args:
        x: (W, C) samples.
        spec: filter settings; dt: sample time [s].
        keep: (M,) ascending indices with a constant step (the kept samples of a window), or None.

    Returns:
        (W, C), or (M, C) with ``keep``.
    """
    x = np.asarray(x, dtype=float)
    bf = _block_filter(spec, float(dt))
    if x.shape[0] <= bf.min_padlen:
        lowpass(x, spec, dt)  # raises the "too few samples" error
    if keep is None or len(keep) == 0:
        out = bf.filtfilt(x)
        return out if keep is None else out[keep]
    # the odd extension lowpass gives the same window (sysid.signals.filtering.edge_pad)
    pad = edge_pad(spec, dt, int(keep[0]), x.shape[0] - 1 - int(keep[-1]))
    step = int(keep[1] - keep[0]) if len(keep) > 1 else bf.P
    if bf.P % step or np.any(np.diff(keep) != step):
        return bf.filtfilt(x, pad=pad)[keep]
    columns = x.shape[1]
    used = bf.pad(x.shape[0]) if pad is None else min(pad, x.shape[0] - 1)
    width = COLUMN_GROUP * max(1, GROUP_ELEMENTS // (COLUMN_GROUP * (x.shape[0] + 2 * used)))
    if columns <= width:
        return bf.filtfilt(x, int(keep[0]), step, pad)[: len(keep)]
    out = np.empty((len(keep), columns))
    for lo in range(0, columns, width):  # the forward pass's (W + 2·padlen, group) at a time
        hi = min(lo + width, columns)
        out[:, lo:hi] = bf.filtfilt(x[:, lo:hi], int(keep[0]), step, pad)[: len(keep)]
    return out
