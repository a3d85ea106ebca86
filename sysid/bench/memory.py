"""Peak memory and wall time of a command run in a child process.

The peak resident set size is the kernel's own figure for that one child: the bench starts
the command with :class:`subprocess.Popen` and reaps it with :func:`os.wait4`, whose
``ru_maxrss`` is the child's high-water mark [KiB on Linux] — unlike
``getrusage(RUSAGE_CHILDREN)``, it does not mix in other children of the bench. The child is a
fresh interpreter, so its figure includes the interpreter and imports (numpy, scipy,
pinocchio, casadi: about 150 MB), as a user's ``sysid fit`` would.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass

from sysid.errors import BenchError

__all__ = ["ChildRun", "run_child", "sysid_command"]


@dataclass(frozen=True)
class ChildRun:
    """What a child process used.

    Attributes:
        peak_rss_mb: peak resident set size [MB = 2**20 bytes].
        seconds: wall time from start to exit [s].
        stdout: what it printed on stdout.
    """

    peak_rss_mb: float
    seconds: float
    stdout: str


def sysid_command(*args: str) -> list[str]:
    """The argv running ``sysid ARGS...`` with this interpreter."""
    return [sys.executable, "-m", "sysid_cli.app", *args]


def run_child(argv: Sequence[str], timeout_s: float = 3600.0) -> ChildRun:
    """Run a command, wait for it and report its peak RSS and wall time.

    Raises:
        BenchError: non-zero exit (its last stderr line is quoted) or timeout.
    """
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        start = time.perf_counter()
        proc = subprocess.Popen(list(argv), stdout=out, stderr=err)
        deadline = start + timeout_s
        while True:
            pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
            if pid:
                break
            if time.perf_counter() > deadline:
                proc.kill()
                os.wait4(proc.pid, 0)
                proc.returncode = -9
                raise BenchError(f"{' '.join(argv[2:4])}: no answer within {timeout_s:.0f} s; run it by hand to see why")
            time.sleep(0.02)
        seconds = time.perf_counter() - start
        proc.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        err.seek(0)
        stdout = out.read().decode(errors="replace")
        stderr = err.read().decode(errors="replace").strip().splitlines()
    if proc.returncode != 0:
        last = stderr[-1] if stderr else f"exit code {proc.returncode}"
        raise BenchError(f"benchmark command failed: {last}")
    return ChildRun(usage.ru_maxrss / 1024.0, seconds, stdout)
