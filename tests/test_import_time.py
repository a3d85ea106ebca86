"""Imports on demand: each command loads only what it uses (``python -X importtime``).

The default tests read the module set of real command runs from ``-X importtime`` (which lists
every module a process imports) and pin the heavy ones out of the commands that do not need
them; the benchmark measures the start-up times against their absolute targets.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from tests.acquisition.import_helpers import motion, write_csv

#: Heavy modules and where they may appear.
HEAVY = ("scipy", "scipy.signal", "casadi", "matplotlib", "mcap_ros2", "pinocchio", "numpy", "pydantic", "rich")
PLOTS_AND_BAGS = ("matplotlib", "mcap_ros2", "mujoco", "pydantic")


def imported(*argv: str, code: str | None = None, cwd: Path | None = None) -> tuple[set[str], int, str]:
    """(modules imported, exit code, stderr) of ``python -X importtime -m sysid_cli.app ARGV`` (or ``-c CODE``)."""
    cmd = [sys.executable, "-X", "importtime"] + (["-c", code] if code is not None else ["-m", "sysid_cli.app", *argv])
    run = subprocess.run(cmd, capture_output=True, text=True, cwd=cwd, timeout=300)
    modules = set()
    other = []
    for line in run.stderr.splitlines():
        if line.startswith("import time:"):
            name = line.rsplit("|", 1)[-1].strip()
            if name != "package":
                modules.add(name)
        else:
            other.append(line)
    return modules, run.returncode, "\n".join(other)


def test_import_sysid_loads_nothing_heavy() -> None:
    modules, code, err = imported(code="import sysid")
    assert code == 0, err
    assert not modules & set(HEAVY), sorted(modules & set(HEAVY))


@pytest.mark.parametrize("argv", [["--help"], ["fit", "--help"], ["import", "--help"], ["excite", "--help"]])
def test_help_loads_no_library(argv: list[str]) -> None:
    modules, code, err = imported(*argv)
    assert code == 0, err
    assert not modules & set(HEAVY), sorted(modules & set(HEAVY))
    # sysid.threads: the CLI defaults BLAS to one thread before anything loads numpy (os and threading only)
    assert not any(m.startswith("sysid.") and m not in ("sysid.errors", "sysid.threads") for m in modules), \
        sorted(m for m in modules if m.startswith("sysid."))


def _csv(tmp_path: Path, ever6) -> Path:
    t = np.arange(300) / 100.0
    q, dq = motion(t, ever6.dof)
    current = np.cos(t)[:, None] + np.arange(ever6.dof)
    header = ["t"] + [f"{j}.{k}" for k in ("q", "dq", "i") for j in ever6.joints]
    return write_csv(tmp_path / "log.csv", header, np.column_stack([t, q, dq, current]))


def test_csv_import_does_not_pull_the_estimation_stack(tmp_path: Path, ever6) -> None:
    src = _csv(tmp_path, ever6)
    modules, code, err = imported("import", str(src), "-o", str(tmp_path / "run.mcap"), "--robot", "ever6", "-q")
    assert code == 0, err
    # scipy.signal came in through acquisition -> plant -> truth -> estimation (issue 16).
    banned = {"scipy.signal", "casadi", "sysid.estimation", "sysid.acquisition.plant", *PLOTS_AND_BAGS}
    assert not modules & banned, sorted(modules & banned)


def test_fit_loads_no_plotting_or_bag_decoding(tmp_path: Path, ever6) -> None:
    src = _csv(tmp_path, ever6)
    modules, code, err = imported("fit", "ever6", str(src), "-o", str(tmp_path / "p.json"), "--json")
    assert code == 0, err
    assert "casadi" in modules and "sysid.signals.iir" in modules  # it solves and filters: those it needs
    # The filters are numpy's (sysid.signals.iir): scipy.signal's 1.5-4 s import is not paid.
    banned = {"scipy.signal", *PLOTS_AND_BAGS}
    assert not modules & banned, sorted(modules & banned)


def _best_wall(cmd: list[str], repeats: int = 7) -> float:
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        subprocess.run(cmd, capture_output=True, check=True, timeout=60)
        best = min(best, time.perf_counter() - start)
    return best


@pytest.mark.benchmark
def test_start_up_times() -> None:
    """Targets of issue 16: ``sysid --help`` and ``sysid fit --help`` under 0.5 s, ``import sysid``
    under 0.3 s (best of 7 wall times, interpreter start-up included: what a user waits for)."""
    times = {"import sysid": _best_wall([sys.executable, "-c", "import sysid"]),
             "sysid --help": _best_wall([sys.executable, "-m", "sysid_cli.app", "--help"]),
             "sysid fit --help": _best_wall([sys.executable, "-m", "sysid_cli.app", "fit", "--help"])}
    print(times)
    assert times["import sysid"] < 0.3, times
    assert times["sysid --help"] < 0.5 and times["sysid fit --help"] < 0.5, times
