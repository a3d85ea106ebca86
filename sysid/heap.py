"""Freed large arrays go back to the operating system, so a fit's resident size is its live data.

glibc serves an allocation from ``mmap`` (returned to the system on free) only above a
threshold that it raises, up to 32 MB, each time such a block is freed; below it, blocks come
from the heap, which keeps their pages after a free and fragments. A fit allocates and frees
window-sized arrays (1-65 MB: regressors, filter passes, MCAP blocks) hundreds of times, so the
threshold climbs and the heap keeps what every pass left: measured on a 12-joint, 1 kHz fit of a
10 min log, 583 MB peak RSS against 520 MB with the threshold fixed at 1 MB, and 488 MB resident
at the end against 189 MB. :func:`release_large_arrays` fixes the threshold (``mallopt``); the
CLI calls it first thing. A user's ``MALLOC_MMAP_THRESHOLD_`` wins, and other C libraries (macOS,
musl) are left alone.
"""

from __future__ import annotations

import ctypes
import os
import sys

__all__ = ["MMAP_THRESHOLD_BYTES", "release_large_arrays"]

#: Allocations from this size up are mapped, and unmapped when freed [bytes].
MMAP_THRESHOLD_BYTES = 1 << 20
_M_MMAP_THRESHOLD = -3  # glibc's mallopt parameter number


def release_large_arrays(threshold: int = MMAP_THRESHOLD_BYTES) -> bool:
    """Fix glibc's mmap threshold at ``threshold`` bytes for this process.

    Returns:
        Whether it took effect (False off Linux/glibc or when ``MALLOC_MMAP_THRESHOLD_`` is set).
    """
    if not sys.platform.startswith("linux") or "MALLOC_MMAP_THRESHOLD_" in os.environ:
        return False
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):  # not glibc
        return False
    mallopt.argtypes, mallopt.restype = (ctypes.c_int, ctypes.c_int), ctypes.c_int
    return bool(mallopt(_M_MMAP_THRESHOLD, int(threshold)))
