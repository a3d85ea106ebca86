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
