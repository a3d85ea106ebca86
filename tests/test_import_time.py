"""Imports on demand: each command loads only what it uses (``python -X importtime``).

The default tests read the module set of real command runs from ``-X importtime`` (which lists
every module a process imports) and pin the heavy ones out of the commands that do not need
them; the benchmark measures the start-up times against their absolute targets.
"""

from __future__ import annotations

import json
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
    # sysid.threads: the CLI defaults BLAS to one thread before anything loads numpy (os and threading only);
    # sysid.heap: it fixes glibc's mmap threshold first thing (ctypes only)
    light = ("sysid.errors", "sysid.threads", "sysid.heap")
    assert not any(m.startswith("sysid.") and m not in light for m in modules), \
        sorted(m for m in modules if m.startswith("sysid."))


def _csv_table(ever6, phase: float = 0.0) -> tuple[list[str], np.ndarray]:
    t = np.arange(300) / 100.0
    q, dq = motion(t + phase, ever6.dof)
    current = np.cos(t + phase)[:, None] + np.arange(ever6.dof)
    header = ["t"] + [f"{j}.{k}" for k in ("q", "dq", "i") for j in ever6.joints]
    return header, np.column_stack([t, q, dq, current])


def _csv(tmp_path: Path, ever6) -> Path:
    return write_csv(tmp_path / "log.csv", *_csv_table(ever6))


def test_csv_import_does_not_pull_the_estimation_stack(tmp_path: Path, ever6) -> None:
    src = _csv(tmp_path, ever6)
    modules, code, err = imported("import", str(src), "-o", str(tmp_path / "run.mcap"), "--robot", "ever6", "-q")
    assert code == 0, err
    # scipy.signal came in through acquisition -> plant -> truth -> estimation (issue 16).
    banned = {"scipy.signal", "casadi", "sysid.estimation", "sysid.acquisition.plant", *PLOTS_AND_BAGS}
    assert not modules & banned, sorted(modules & banned)


#: Packages the CSV fit (``sysid fit ROBOT log.csv --validate val.csv -o params.json``, the whole job of
#: ``sysid bench --whole-job``) must not import, with what each cost it (issue 16): scipy 0.15-0.3 s
#: (scipy.linalg for one pivoted QR and the active set's Cholesky: numpy now), mcap and the MCAP
#: reader/writer 40-75 ms (a CSV is read, no MCAP), matplotlib and the bag decoders (plots, bags only),
#: numpy.ma 15-40 ms (np.median's masked-array check: sysid.median).
CSV_FIT_BANNED = ("scipy", "mcap", "mcap_ros2", "rosbags", "matplotlib", "mujoco", "pydantic", "numpy.ma",
                  "sysid.dataset.mcap_io", "sysid.dataset.mcap_reader", "sysid.dataset.mcap_chunks",
                  "sysid.dataset.ros2_bag")
#: Loaded by a run only when it starts worker processes (15-55 ms): not by importing the fit's modules.
WORKERS = ("multiprocessing", "concurrent.futures.process")


def _banned(modules: set[str], packages: tuple[str, ...]) -> list[str]:
    """The modules that are one of ``packages`` or inside one."""
    return sorted(m for m in modules if any(m == p or m.startswith(p + ".") for p in packages))


def test_fit_loads_no_plotting_or_bag_decoding(tmp_path: Path, ever6) -> None:
    src = _csv(tmp_path, ever6)
    val = write_csv(tmp_path / "val.csv", *_csv_table(ever6, 1))
    modules, code, err = imported("fit", "ever6", str(src), "--validate", str(val), "-o", str(tmp_path / "p.json"),
                                  "--json")
    assert code == 0, err
    assert "casadi" in modules and "sysid.signals.iir" in modules  # it solves and filters: those it needs
    assert "sysid.acquisition.import_csv" in modules  # and it did read the CSV logs
    # The filters are numpy's (sysid.signals.iir): scipy.signal's 1.5-4 s import is not paid; the base
    # parameters' pivoted QR and the active set's solves are numpy's: no scipy at all.
    assert not _banned(modules, CSV_FIT_BANNED), _banned(modules, CSV_FIT_BANNED)


def test_the_csv_fit_modules_import_nothing_heavy() -> None:
    """The modules the CSV fit path imports, in a fresh interpreter: sys.modules holds none of the banned."""
    code = ("import json, sys\n"
            "import sysid_cli.app, sysid_cli.fit_cmds\n"
            "import sysid.pipeline.fit_job, sysid.acquisition.import_source, sysid.acquisition.importer\n"
            "import sysid.acquisition.import_csv, sysid.acquisition.import_bag, sysid.acquisition.import_mapping\n"
            "import sysid.estimation, sysid.estimation.pipeline, sysid.estimation.select, sysid.estimation.qp\n"
            "import sysid.regressor.base, sysid.regressor.kernel, sysid.dataset, sysid.model.registry\n"
            "from sysid.dataset import Dataset, iter_dataset_chunks\n"
            "print(json.dumps(sorted(sys.modules)))")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    modules = set(json.loads(run.stdout))
    assert "pinocchio" in modules and "sysid.dataset.record" in modules  # what it does need is there
    assert not _banned(modules, CSV_FIT_BANNED + WORKERS), _banned(modules, CSV_FIT_BANNED + WORKERS)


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
