"""A fit stopped by SIGINT, SIGTERM or SIGKILL, its output captured through pipes (cli/app.py, sysid/threads.py).

What a script, CI job or ``timeout`` sees: ``communicate()`` returns (no forked worker keeps the
dead command's stdout/stderr open), no process of the command is left after 5 s, the old
``-o`` file is intact (or, when the fit finished before the signal, replaced by a complete one),
and SIGINT/SIGTERM end with one line and exit code 130/143.
"""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from sysid.dataset import write_dataset
from sysid.model import load_robot
from sysid.regressor import Regressor

from tests.helpers import consistent_truth, synthetic_dataset

OLD = b'{"old": "params a stopped fit must not replace"}\n'


__all__ = ["expect_stopped", "make_logs", "stop_fit"]


@pytest.fixture(scope="module")
def logs(tmp_path_factory) -> Path:
    return make_logs(tmp_path_factory.mktemp("signals"))


def make_logs(folder: Path) -> Path:
    """train.mcap (30 s) and val.mcap (20 s) of ever6 in ``folder``."""
    robot = load_robot("ever6")
    truth = consistent_truth(Regressor(robot), seed=41)
    write_dataset(synthetic_dataset(robot, truth, seconds=30.0, seed=42), folder / "train.mcap")
    write_dataset(synthetic_dataset(robot, truth, seconds=20.0, seed=43), folder / "val.mcap")
    return folder


def _alive(session: int) -> list[str]:
    """Processes of the session that are not zombies (a zombie is dead; only its parent's reaping is left)."""
    alive = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:  # ended meanwhile
            continue
        if int(fields[3]) == session and fields[0] != "Z":  # fields: state, ppid, pgrp, session
            alive.append(entry.name)
    return alive


def _handles_sigterm(pid: int) -> bool:
    """Whether the process catches SIGTERM yet (the CLI installs its handler once it has started)."""
    try:
        caught = next(line for line in Path(f"/proc/{pid}/status").read_text().splitlines() if line.startswith("SigCgt"))
    except (OSError, StopIteration):
        return False
    return bool(int(caught.split()[1], 16) & (1 << (signal.SIGTERM - 1)))


def stop_fit(folder: Path, signum: int, delay_s: float, argv: list[str] | None = None) -> tuple[int, str]:
    """Start the fit (``argv``: ``{train}``, ``{val}``, ``{out}`` replaced) with pipes, send ``signum`` ``delay_s`` after the CLI has started (its signal
    handlers installed: before, Python is still importing, and SIGTERM's default action ends it
    before it has started anything); its exit code and stderr."""
    out = folder / "old.json"
    out.write_bytes(OLD)
    argv = argv or ["fit", "ever6", "{train}", "--validate", "{val}", "-o", "{out}"]
    argv = [sys.executable, "-m", "sysid_cli.app", *(a.format(train=folder / "train.mcap", val=folder / "val.mcap",
                                                             out=out) for a in argv)]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    deadline = time.monotonic() + 30
    while not _handles_sigterm(proc.pid) and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.005)
    if not _handles_sigterm(proc.pid):  # the fit ran (or ended) without ever catching SIGTERM
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        raise AssertionError("the CLI never installed its SIGTERM handler")
    time.sleep(delay_s)
    proc.send_signal(signum)
    try:  # a worker holding the pipes would keep communicate() waiting: the hang this guards against
        _, err = proc.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        raise AssertionError(f"signal {signum} after {delay_s:.2f} s: the output pipes stayed open 20 s") from None
    deadline = time.monotonic() + 5.0
    while _alive(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    left = _alive(proc.pid)
    if left:
        os.killpg(proc.pid, signal.SIGKILL)
    assert not left, f"signal {signum} after {delay_s:.2f} s: processes {left} alive 5 s later"
    text = err.decode(errors="replace")
    assert "Traceback" not in text, text
    if out.read_bytes() != OLD:  # renamed into place before the signal (the fit had finished): complete
        assert json.loads(out.read_text())["schema"].startswith("sysid.params/")
    else:
        assert proc.returncode != 0, "exit 0 without writing the output"
    assert not list(folder.glob(".old.json.*")), "a temporary file was left"
    return proc.returncode, text


def expect_stopped(signum: int, rc: int, err: str) -> None:
    if rc == 0:
        return
    lines = [line for line in err.splitlines() if line.strip() and not line.startswith("sysid: warning:")]
    if signum == signal.SIGKILL:
        assert rc == -signal.SIGKILL
    else:
        assert rc == {signal.SIGINT: 130, signal.SIGTERM: 143}[signum], err
        assert lines[-1] == {signal.SIGINT: "sysid: interrupted", signal.SIGTERM: "sysid: terminated (SIGTERM)"}[signum]


@pytest.mark.parametrize("signum", [signal.SIGTERM, pytest.param(signal.SIGKILL, marks=pytest.mark.slow)],
                         ids=["SIGTERM", "SIGKILL"])
def test_a_fit_stopped_while_its_workers_run_leaves_nothing_and_hangs_nothing(logs: Path, signum: int) -> None:
    rc, err = stop_fit(logs, signum, 0.6)  # the candidates' and validation's workers are running
    expect_stopped(signum, rc, err)


@pytest.mark.slow
def test_sigterm_and_sigkill_at_20_random_instants_of_a_fit(logs: Path) -> None:
    rng = random.Random(29)
    for k in range(20):
        signum = (signal.SIGTERM, signal.SIGKILL, signal.SIGINT)[k % 3] if k % 5 == 4 else \
            (signal.SIGTERM, signal.SIGKILL)[k % 2]
        rc, err = stop_fit(logs, signum, rng.uniform(0.0, 2.0))  # start-up, reading, workers, writing
        expect_stopped(signum, rc, err)


def test_a_signal_after_the_command_finished_leaves_its_exit_code() -> None:
    """The console script's process ends once main returns: a SIGTERM arriving in that window (a
    ``timeout`` firing just as the fit ends) is ignored, not given its default action, which would
    kill the finished process and turn its exit code into -15."""
    code = ("import os, signal; from sysid_cli.app import main; "
            "rc = main(['models'], exiting=True); os.kill(os.getpid(), signal.SIGTERM); "
            "raise SystemExit(rc)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, timeout=60)
    assert done.returncode == 0, done.stderr.decode()
