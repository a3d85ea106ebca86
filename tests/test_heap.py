"""sysid.heap: with the threshold fixed, freed window-sized arrays leave the resident set."""

from __future__ import annotations

import subprocess
import sys

import pytest

_CHILD = """
import sys
import numpy as np
from sysid.heap import release_large_arrays
took = release_large_arrays() if sys.argv[1] == "1" else False
def rss():
    with open("/proc/self/status") as f:
        return next(int(l.split()[1]) for l in f if l.startswith("VmRSS")) / 1024
big = np.ones(20 * 2**17); del big          # a 20 MB block freed: glibc raises its threshold to 20 MB
before = rss()
held, pins = [], []
for _ in range(40):  # 40 arrays of 2 MB, each followed by a small one that stays (as a fit's results do)
    held.append(np.ones(2**18))
    pins.append(np.ones(64))
del held
print(took, rss() - before)
"""


def _retained(release: bool) -> tuple[bool, float]:
    out = subprocess.run([sys.executable, "-c", _CHILD, "1" if release else "0"], capture_output=True, text=True,
                         check=True, env={"PATH": "/usr/bin:/bin"}).stdout.split()
    return out[0] == "True", float(out[1])


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's mallopt")
def test_freed_arrays_leave_the_resident_set():
    took, retained = _retained(True)
    if not took:
        pytest.skip("not glibc")
    _, default = _retained(False)
    # 80 MB were allocated and freed: mapped blocks go back whole (a few MB of interpreter noise
    # allowed); the default heap keeps the holes between the small arrays that stay (measured
    # 80 MB here), which is what the CLI avoids
    assert retained < 8.0, (retained, default)
    assert default > retained + 40.0, (retained, default)


_REUSE = """
import numpy as np
from sysid.heap import release_large_arrays, reuse_freed_arrays
def rss():
    with open("/proc/self/status") as f:
        return next(int(l.split()[1]) for l in f if l.startswith("VmRSS")) / 1024
with reuse_freed_arrays() as before_fixing:  # not this process's allocator yet: nothing changes
    pass
release_large_arrays()
start = rss()
with reuse_freed_arrays() as took:
    for _ in range(3):  # a pass's arrays, freed and allocated again by the next pass
        held, pins = [np.ones(2**18) for _ in range(20)], []
        for h in held:
            pins.append(np.ones(64))
        del held
    inside = rss() - start
outside = rss() - start
print(before_fixing, took, inside, outside)
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's mallopt")
def test_reused_arrays_stay_inside_the_block_and_leave_after():
    out = subprocess.run([sys.executable, "-c", _REUSE], capture_output=True, text=True, check=True,
                         env={"PATH": "/usr/bin:/bin"}).stdout.split()
    before_fixing, took, inside, outside = out[0] == "True", out[1] == "True", float(out[2]), float(out[3])
    if not took:
        pytest.skip("not glibc")
    assert not before_fixing  # a library user's allocator is left alone
    # 40 MB of 2 MB blocks freed inside the block stay for the next pass (they are reused, not
    # mapped again: three passes hold one pass's worth); malloc_trim returns them after it
    assert 30.0 < inside < 60.0, inside
    assert outside < inside - 25.0, (inside, outside)


_HUGE = """
import numpy as np
from sysid.heap import HUGE_TOP_BYTES, release_large_arrays, reuse_freed_arrays
def advised_heap():
    # the heap's stretches advised as huge pages (VmFlags "hg"), in MB
    total, current = 0, None
    with open("/proc/self/smaps") as f:
        for line in f:
            head = line.split()
            if "-" in head[0] and len(head) >= 5:
                lo, hi = (int(x, 16) for x in head[0].split("-"))
                current = (hi - lo) if (len(head) > 5 and head[5] == "[heap]") else None
            elif head[0] == "VmFlags:" and current is not None and "hg" in head[1:]:
                total += current
    return total / 2**20
release_large_arrays()
before = advised_heap()
with reuse_freed_arrays():
    inside = advised_heap()
    # arrays below numpy's own advice (4 MB and up), carved from the advised top: their first
    # writes fault in 2 MB pages
    arrays = [np.ones(2**17) for _ in range(8)]
    with open("/proc/self/smaps_rollup") as f:
        huge = next(int(l.split()[1]) for l in f if l.startswith("AnonHugePages")) / 1024
print(before, inside, HUGE_TOP_BYTES / 2**20, huge)
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's heap, Linux's huge pages")
def test_the_reused_heaps_top_is_advised_as_huge_pages():
    """Entering the block advises the heap's free top as transparent huge pages (untouched: a forked
    worker's first writes there are huge-page faults of its own), and an array carved from it is
    backed by them."""
    try:
        with open("/sys/kernel/mm/transparent_hugepage/enabled") as handle:
            if "[never]" in handle.read():
                pytest.skip("transparent huge pages are off on this kernel")
    except OSError:
        pytest.skip("no transparent huge pages on this kernel")
    out = subprocess.run([sys.executable, "-c", _HUGE], capture_output=True, text=True, check=True,
                         env={"PATH": "/usr/bin:/bin"}).stdout.split()
    before, inside, size, huge = (float(x) for x in out)
    assert before == 0.0
    # the two blocks' 2 MB-aligned interior: all of it but at most one page at each end
    assert size - 4.0 <= inside <= size + 4.0, (inside, size)
    assert huge >= 4.0, huge  # 8 MB written in 1 MB arrays, most of it in huge pages
