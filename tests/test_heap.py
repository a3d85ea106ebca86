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
