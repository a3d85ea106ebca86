"""A recorder killed with SIGKILL leaves a readable .partial file missing at most ~1 s."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from sysid.dataset import read_dataset
from sysid.errors import DatasetWarning

RATE = 100.0  # Hz of log time, paced in real time by the child
KILL_AFTER = 170  # samples the parent waits for (1.7 s of log time, between two flushes)

CHILD = textwrap.dedent(
    """
    import sys, time
    import numpy as np
    from sysid.dataset import DatasetWriter

    rate = float(sys.argv[2])
    names = ("j1", "j2", "j3")
    offsets = np.arange(3.0)
    with DatasetWriter(sys.argv[1], names, {"source": "sigkill-test"}) as writer:
        start = time.monotonic()
        i = 0
        while True:
            t = i / rate
            delay = start + t - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            q = np.sin(t + offsets)
            writer.append(t, q, 2.0 * q, 3.0 * q, 4.0 * q, q_ref=q + 1.0)
            print(i, flush=True)
            i += 1
    """
)


@pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="needs POSIX SIGKILL")
def test_sigkill_mid_recording_keeps_all_but_the_last_second(tmp_path: Path) -> None:
    final = tmp_path / "rec.mcap"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(Path(__file__).parents[2]), os.environ.get("PYTHONPATH", "")])}
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(final), str(RATE)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        assert child.stdout is not None
        last = -1
        while last < KILL_AFTER:
            line = child.stdout.readline()
            assert line, f"child ended early: {child.stderr.read() if child.stderr else ''}"
            last = int(line)
        child.send_signal(signal.SIGKILL)
        child.wait(timeout=10)
        # Lines already in the pipe are samples appended before the kill.
        last = max([last, *(int(x) for x in child.stdout.read().split())])
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
    assert child.returncode == -signal.SIGKILL
    partial = final.with_suffix(".mcap.partial")
    assert partial.exists() and not final.exists()
    with pytest.warns(DatasetWarning, match=r"rec\.mcap\.partial: recovered \d+ whole samples"):
        ds = read_dataset(partial)
    appended_until = last / RATE
    # The contract: all but at most the last second of log time survives (the writer
    # flushes every 0.25 s, so in practice the gap is about 0.25 s).
    assert ds.t[-1] >= appended_until - 1.0, (ds.t[-1], appended_until)
    print(f"sigkill: appended until {appended_until:.2f} s, recovered until {ds.t[-1]:.2f} s")
    # At most one sample can have been appended after its line was printed.
    assert ds.n_samples <= last + 2
    # Recovered samples are a gap-free prefix with the values the child wrote.
    np.testing.assert_array_equal(ds.t, np.arange(ds.n_samples) / RATE)
    q = np.sin(ds.t[:, None] + np.arange(3.0))
    np.testing.assert_array_equal(ds.q, q)
    np.testing.assert_array_equal(ds.tau, 4.0 * q)
    np.testing.assert_array_equal(ds.q_ref, q + 1.0)
    assert ds.metadata == {"source": "sigkill-test"} and ds.names == ("j1", "j2", "j3")
