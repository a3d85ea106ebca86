"""Peak memory and wall time of a command run in a child process.

The peak resident set size is the kernel's own figure for that one child: the bench starts
the command with :class:`subprocess.Popen` and reaps it with :func:`os.wait4`, whose
``ru_maxrss`` is the child's high-water mark [KiB on Linux] — unlike
``getrusage(RUSAGE_CHILDREN)``, it does not mix in other children of the bench. The child is a
fresh interpreter, so its figure includes the interpreter and imports (numpy, scipy,
pinocchio, casadi: about 150 MB), as a user's ``sysid fit`` would.

Linux keeps the high-water mark of the memory a process had *before* its ``exec`` (with
vfork, the parent's own): a child started directly from a bench or test process that holds
400 MB reports at least 400 MB. So the command is started by a small launcher interpreter
(about 10 MB), which runs it, reaps it with ``wait4`` and hands its ``ru_maxrss`` back in a
file: the figure is the command's own, whatever size the caller has.
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from dataclasses import dataclass

from sysid.errors import BenchError

__all__ = ["ChildRun", "SampledRun", "compile_sysid", "run_child", "run_child_sampled", "sysid_command",
           "tree_pss_mb"]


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


_LAUNCHER = (
    "import os, subprocess, sys\n"
    "child = subprocess.Popen(sys.argv[2:])\n"
    "_, status, usage = os.wait4(child.pid, 0)\n"
    "with open(sys.argv[1], 'w') as out:\n"
    "    out.write(str(usage.ru_maxrss))\n"
    "sys.exit(os.waitstatus_to_exitcode(status))\n"
)


def sysid_command(*args: str) -> list[str]:
    """The argv running ``sysid ARGS...`` with this interpreter."""
    return [sys.executable, "-m", "sysid_cli.app", *args]


def run_child(argv: Sequence[str], timeout_s: float = 3600.0) -> ChildRun:
    """Run a command, wait for it and report its peak RSS and wall time.

    Raises:
        BenchError: non-zero exit (its last stderr line is quoted) or timeout.
    """
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err, \
            tempfile.TemporaryDirectory(prefix="sysid-bench-") as folder:
        peak_file = os.path.join(folder, "maxrss")
        start = time.perf_counter()
        proc = subprocess.Popen([sys.executable, "-c", _LAUNCHER, peak_file, *argv], stdout=out, stderr=err,
                                start_new_session=True)
        seconds, timed_out = _waited(proc, start, timeout_s)
        if timed_out:
            raise BenchError(f"{' '.join(argv[2:4])}: no answer within {timeout_s:.0f} s; run it by hand to see why")
        out.seek(0)
        err.seek(0)
        stdout = out.read().decode(errors="replace")
        stderr = err.read().decode(errors="replace").strip().splitlines()
        if proc.returncode != 0 or not os.path.exists(peak_file):
            last = stderr[-1] if stderr else f"exit code {proc.returncode}"
            raise BenchError(f"benchmark command failed: {last}")
        with open(peak_file) as handle:
            peak_kib = float(handle.read())
    return ChildRun(peak_kib / 1024.0, seconds, stdout)


def _waited(proc: subprocess.Popen, start: float, timeout_s: float) -> tuple[float, bool]:
    """Wait for ``proc`` (its process group killed after ``timeout_s``): the seconds from ``start``
    to its exit, and whether it was killed.

    A blocking wait, the timeout kept by a timer: ``Popen.wait(timeout)`` polls with sleeps that
    grow to 50 ms, so it saw a 0.55 s command end up to 50 ms late, and every time it measured was
    rounded up to that grain.
    """
    import threading

    killed = threading.Event()

    def kill() -> None:
        killed.set()
        with contextlib.suppress(OSError):
            os.killpg(proc.pid, 9)

    timer = threading.Timer(timeout_s, kill)
    timer.daemon = True
    timer.start()
    try:
        proc.wait()
        seconds = time.perf_counter() - start
    finally:
        timer.cancel()
    return seconds, killed.is_set()


def _children(pid: int) -> list[int]:
    try:
        with open(f"/proc/{pid}/task/{pid}/children", encoding="ascii") as handle:
            return [int(x) for x in handle.read().split()]
    except OSError:
        return []


def _pss_kib(pid: int) -> int:
    try:
        with open(f"/proc/{pid}/smaps_rollup", encoding="ascii") as handle:
            return next((int(line.split()[1]) for line in handle if line.startswith("Pss:")), 0)
    except (OSError, ValueError):
        return 0


def tree_pss_mb(pid: int, include_root: bool = True) -> tuple[float, int]:
    """The summed proportional set size of a process and its descendants [MB], and how many there are.

    PSS (``/proc/PID/smaps_rollup``) shares each page among the processes mapping it, so the sum
    over a forked tree counts the pages the children share with their parent once (a sum of RSS
    counts them once per process). 0 for processes that are gone or unreadable.
    """
    todo, seen, total = [pid], 0, 0
    while todo:
        current = todo.pop()
        todo.extend(_children(current))
        if current == pid and not include_root:
            continue
        total += _pss_kib(current)
        seen += 1
    return total / 1024.0, seen


@dataclass(frozen=True)
class SampledRun:
    """A child run with its process tree watched.

    Attributes:
        run: peak RSS of the command itself, wall time and stdout (:class:`ChildRun`).
        peak_tree_pss_mb: the largest summed PSS of the command and its descendants seen [MB].
        peak_processes: the most processes of that tree seen at once (the command included).
    """

    run: ChildRun
    peak_tree_pss_mb: float
    peak_processes: int


def run_child_sampled(argv: Sequence[str], timeout_s: float = 3600.0, every_s: float = 0.05) -> SampledRun:
    """:func:`run_child`, the command's process tree's PSS sampled every ``every_s`` meanwhile.

    Raises:
        BenchError: as :func:`run_child`.
    """
    import threading

    peak = {"pss": 0.0, "procs": 0}
    done = threading.Event()
    me = os.getpid()

    def watch() -> None:
        while not done.wait(every_s):
            for launcher in _children(me):  # the launcher's tree: the command and its workers
                pss, procs = tree_pss_mb(launcher, include_root=False)
                if procs:
                    peak["pss"], peak["procs"] = max(peak["pss"], pss), max(peak["procs"], procs)

    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    try:
        run = run_child(argv, timeout_s)
    finally:
        done.set()
        watcher.join()
    return SampledRun(run, peak["pss"], peak["procs"])


def compile_sysid() -> bool:
    """Byte-compile sysid and its CLI where they are installed, as ``pip install`` does.

    An editable install on a machine that sets ``PYTHONDONTWRITEBYTECODE`` (this project's does)
    recompiles every sysid module at each start: 0.2–0.3 s of a 1–2 s job that a user's install,
    whose bytecode pip wrote, never pays; numpy, pinocchio and FIGAROH are compiled already.

    Returns:
        Whether every module compiled (False: some folder was not writable; the timing then
        includes the compilation, as before).
    """
    import compileall
    import importlib.util

    ok = True
    for name in ("sysid", "sysid_cli"):  # found, not imported (the CLI sits above the library)
        spec = importlib.util.find_spec(name)
        if spec is None or spec.origin is None:
            ok = False
            continue
        ok &= bool(compileall.compile_dir(str(Path(spec.origin).parent), quiet=2))
    return ok
