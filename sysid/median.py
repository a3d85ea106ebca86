"""The median of a 1-D float array, equal to ``np.median`` bit for bit, without importing numpy.ma.

``np.median`` checks its input for masked arrays through ``np.ma``, whose first import costs
15-40 ms on the project's machine: a tenth of a CSV fit's whole start-up. Every
fit and import takes the median of its time steps, so sysid's own uses go through this.
"""

from __future__ import annotations

import numpy as np

__all__ = ["median"]


def median(x: np.ndarray) -> float:
    """The median of x as ``float(np.median(x))`` computes it: the middle element after a partial
    sort, the mean of the two middle ones for an even count, NaN when x holds a NaN.

    Args:
        x: (N,) values, N ≥ 1.

    Raises:
        ValueError: x is empty.
    """
    a = np.asarray(x, dtype=float).ravel()
    n = a.size
    if n == 0:
        raise ValueError("median of an empty array")
    half = n // 2
    kth = [half - 1, half, n - 1] if n % 2 == 0 else [half, n - 1]
    part = np.partition(a, kth)
    if np.isnan(part[-1]):  # the partition puts NaN last, as np.median's check finds it
        return float("nan")
    return float(part[half]) if n % 2 else float(np.mean(part[half - 1:half + 1]))
