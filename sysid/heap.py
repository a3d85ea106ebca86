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

A short log is the other way round: its few passes allocate the same few-MB arrays again and
again, and a freshly mapped block faults its pages in on every pass (a 30 s, 100 Hz Panda job
with these thresholds set through glibc's own variables for the whole process: a worker's
second pass 18 ms against 38 ms; set by this module from the candidates on, the whole job's
gain is within the bench's noise, ~1 %). :func:`reuse_freed_arrays` lets such work keep its freed blocks in the heap
for the next pass, and gives them back when it ends (``malloc_trim``). The fit uses it for the
cut-off, prior and delay candidates' scoring passes, whose windows are bounded whatever the log
(a 12 s, 1 kHz, 12-joint log: 209 000 page faults and 0.84 s of system time without it, 76 000
and 0.48 s with it), and through the fit's own pass when every training file is short (one
block): the heap then holds a few bounded passes' arrays at most.

The first pass still faults in every page it touches, 4 KB at a time (numpy advises only arrays
of 4 MB and up as huge pages), and so does each forked worker's. Entering the block therefore
extends the heap by :data:`HUGE_TOP_BYTES`, untouched, advised as transparent huge pages: the
passes' arrays are carved from it and fault in 2 MB at a time (32 MB of 4 KB faults: 16 ms here,
3.8 ms in huge pages; the 12 s log's first scoring pass 49 → 36 ms, in the parent and in each
worker; a whole default fit 25-35 ms faster).
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys
from collections.abc import Iterator

__all__ = ["MMAP_THRESHOLD_BYTES", "REUSE_THRESHOLD_BYTES", "release_large_arrays", "reuse_freed_arrays"]

#: Allocations from this size up are mapped, and unmapped when freed [bytes].
MMAP_THRESHOLD_BYTES = 1 << 20
#: Inside :func:`reuse_freed_arrays`: blocks up to this size come from the heap, and the heap is
#: trimmed only past twice as much free at its top [bytes] (glibc's own dynamic limit).
REUSE_THRESHOLD_BYTES = 32 << 20
#: Heap advised as transparent huge pages on entering :func:`reuse_freed_arrays` [bytes].
HUGE_TOP_BYTES = 48 << 20
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3  # glibc's mallopt parameter numbers
_MADV_HUGEPAGE, _HUGE_PAGE = 14, 2 << 20
_STATE: dict = {"threshold": None}  # the threshold release_large_arrays fixed (None: not this process's)


def release_large_arrays(threshold: int = MMAP_THRESHOLD_BYTES) -> bool:
    """Fix glibc's mmap threshold at ``threshold`` bytes for this process.

    Returns:
        Whether it took effect (False off Linux/glibc or when ``MALLOC_MMAP_THRESHOLD_`` is set).
    """
    if not sys.platform.startswith("linux") or "MALLOC_MMAP_THRESHOLD_" in os.environ:
        return False
    libc = _glibc()
    if libc is None:
        return False
    took = bool(libc.mallopt(_M_MMAP_THRESHOLD, int(threshold)))
    if took:
        _STATE["threshold"] = int(threshold)
    return took


@contextlib.contextmanager
def reuse_freed_arrays(threshold: int = REUSE_THRESHOLD_BYTES) -> Iterator[bool]:
    """Within the block, freed blocks up to ``threshold`` bytes stay in the heap for reuse; after
    it, :func:`release_large_arrays`'s threshold again and the free heap returned to the system.

    Only where this process fixed the threshold itself (the CLI): a library user's allocator is
    never changed. Forked workers started inside the block inherit it.

    Yields:
        Whether it took effect.
    """
    fixed = _STATE["threshold"]
    if fixed is None:
        yield False
        return
    libc = _glibc()  # not None: release_large_arrays found it
    libc.mallopt(_M_TRIM_THRESHOLD, 2 * int(threshold))
    libc.mallopt(_M_MMAP_THRESHOLD, int(threshold))
    _huge_top(libc, min(int(threshold), HUGE_TOP_BYTES // 2))
    try:
        yield True
    finally:
        libc.mallopt(_M_MMAP_THRESHOLD, fixed)
        libc.mallopt(_M_TRIM_THRESHOLD, 128 << 10)  # glibc's default trim threshold
        libc.malloc_trim(0)


def _huge_top(libc, block: int, blocks: int = 2) -> bool:
    """Extend the heap by ``blocks`` × ``block`` bytes, untouched, advised as transparent huge pages
    (``madvise(MADV_HUGEPAGE)``), and leave them free at its top, where the next allocations are
    carved from: their first writes fault in 2 MB pages, not 4 KB ones.

    A forked worker inherits the advice and, the pages being untouched, none of them shared:
    its own first writes are huge-page faults too. Returns whether the advice took (False where
    the kernel has no transparent huge pages, or the blocks did not come from the heap's top).
    """
    if not _thp_advisable():
        return False
    pointers = [libc.malloc(block) for _ in range(blocks)]
    try:
        if not all(pointers):
            return False
        lo, hi = min(pointers), max(pointers) + block
        if hi - lo > blocks * block + (1 << 16):  # not one stretch of the heap
            return False
        start, stop = -(-lo // _HUGE_PAGE) * _HUGE_PAGE, hi // _HUGE_PAGE * _HUGE_PAGE
        return stop > start and libc.madvise(start, stop - start, _MADV_HUGEPAGE) == 0
    finally:
        for pointer in pointers:
            if pointer:
                libc.free(pointer)


def _thp_advisable() -> bool:
    """Whether transparent huge pages serve ``madvise`` d memory on this kernel."""
    try:
        with open("/sys/kernel/mm/transparent_hugepage/enabled") as handle:
            mode = handle.read()
    except OSError:
        return False
    return "[never]" not in mode


def _glibc():
    """This process's C library with ``mallopt`` and ``malloc_trim`` typed, or None (not glibc)."""
    try:
        libc = ctypes.CDLL(None)
        libc.mallopt.argtypes, libc.mallopt.restype = (ctypes.c_int, ctypes.c_int), ctypes.c_int
        libc.malloc_trim.argtypes, libc.malloc_trim.restype = (ctypes.c_size_t,), ctypes.c_int
        libc.malloc.argtypes, libc.malloc.restype = (ctypes.c_size_t,), ctypes.c_size_t
        libc.free.argtypes, libc.free.restype = (ctypes.c_size_t,), None
        libc.madvise.argtypes, libc.madvise.restype = (ctypes.c_size_t, ctypes.c_size_t, ctypes.c_int), ctypes.c_int
    except (OSError, AttributeError):
        return None
    return libc
