"""Fractional-sample delays: a signal read at ``t − d`` on its own sample grid.

A drive that reports averaged current (an EPOS's first-order low-pass), or a log that stamps
channels at different points of the control loop, makes the torque channel lag the
kinematics by a delay ``d`` that is rarely a whole number of samples. The fit undoes it by
delaying the kinematics by the same amount before filtering (:class:`Preprocessing`'s
``delay_s``): the regressor is then evaluated at ``q(t − d)`` against the torque at ``t``,
and the measured torque, hence the noise the fit is scored on, is left untouched.

:func:`delay_signal` shifts by the whole samples exactly and by the fraction with 4-point
(cubic) Lagrange interpolation, whose relative error on a sinusoid is at most
``u(1−u)(1+u)(2−u)/24 · (ωΔt)⁴`` (``u`` the fraction): 6e-6 for a 2 Hz motion sampled at
100 Hz, against ``u(1−u)/2 · (ωΔt)²`` = 2e-3 for linear interpolation. Samples past either end
take the end value (the edges fall in the windows' settling margins, which are never kept).
"""

from __future__ import annotations

import math

import numpy as np

from sysid.errors import InputError

__all__ = ["MAX_DELAY_S", "delay_signal", "lagrange_weights"]

#: The largest delay [s] a fit accepts between its channels, either sign (drives average over
#: milliseconds; a delay of a tenth of a second is a logging fault to repair on import).
MAX_DELAY_S = 0.1


def lagrange_weights(u: float) -> np.ndarray:
    """Weights (4,) of samples ``k−1, k, k+1, k+2`` for the value at ``k + u``, ``0 <= u < 1``."""
    return np.array([-u * (u - 1.0) * (u - 2.0) / 6.0, (u + 1.0) * (u - 1.0) * (u - 2.0) / 2.0,
                     -(u + 1.0) * u * (u - 2.0) / 2.0, (u + 1.0) * u * (u - 1.0) / 6.0])


def delay_signal(x: np.ndarray, samples: float) -> np.ndarray:
    """``x`` delayed by ``samples`` (fractional) sample periods: ``y[k] = x(k − samples)``.

    Args:
        x: (W,) or (W, n) signal on a uniform grid, samples along axis 0.
        samples: the delay in sample periods (negative: an advance); finite.

    Returns:
        Array of x's shape (a new array; x itself when ``samples`` is 0).

    Raises:
        InputError: a non-finite delay.
    """
    if not math.isfinite(samples):
        raise InputError(f"delay: expected a finite number of samples, got {samples!r}")
    x = np.asarray(x, dtype=float)
    if samples == 0.0 or x.shape[0] == 0:
        return x
    position = -float(samples)  # y[k] = x(k + position)
    whole = math.floor(position)
    u = position - whole
    index = np.arange(x.shape[0]) + whole
    if u < 1e-12:  # a whole number of samples: exact
        return x[np.clip(index, 0, x.shape[0] - 1)]
    last = x.shape[0] - 1
    out = np.zeros_like(x)
    for offset, weight in zip((-1, 0, 1, 2), lagrange_weights(u)):
        out += weight * x[np.clip(index + offset, 0, last)]
    return out
