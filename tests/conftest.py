"""Shared fixtures (the bundled robots, a folder every worker sees) and the order files run in."""

from __future__ import annotations

import os

# One BLAS thread per test process, as the CLI runs (sysid.threads.one_blas_thread_by_default):
# the suite runs two xdist workers on two cores, and their CLI subprocesses inherit this.
for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

import pytest  # noqa: E402

from sysid.model import load_robot  # noqa: E402


@pytest.fixture(scope="session")
def ever6():
    """The bundled ever6 with its default identified joints."""
    return load_robot("ever6")


@pytest.fixture(scope="session")
def shared_root(tmp_path_factory):
    """A folder both xdist workers of this session see (where tests/shared_runs.py computes once)."""
    base = tmp_path_factory.getbasetemp()
    return base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base


@pytest.fixture(scope="session")
def vsa_torso():
    """The bundled vsa_torso, all 8 joints identified."""
    return load_robot("vsa_torso")


#: The default suite's longest files, longest first (seconds per file, one process, 2026-12-22: 40,
#: 28, 19, 17, 16, 12, 14, 12, then 12-6). ``--dist loadfile`` hands whole files to the two workers in
#: collection order (``--no-loadscope-reorder``); starting with these leaves only short files for the
#: end, so neither worker idles while the other finishes a long one (xdist's own order, most tests
#: first, put these few-test files last). test_scenarios.py computes the run it shares with
#: test_identification.py (tests/shared_runs.py); the latter comes a few files later, when it is ready.
LONGEST_FIRST = (
    "tests/cli/test_demo_report.py",
    "tests/validation/test_scenarios.py",
    "tests/test_notebooks.py",
    "tests/integration/test_vsa_torso_loop.py",
    "tests/bench/test_bench.py",
    "tests/integration/test_identification.py",
    "tests/excitation/test_safety_property.py",
    "tests/report/test_figures.py",
    "tests/estimation/test_load_friction.py",
    "tests/estimation/test_payload.py",
    "tests/dataset/test_chunks.py",
    "tests/estimation/test_drive_gains.py",
    "tests/integration/test_mujoco_cross_engine.py",
    "tests/acquisition/test_acq_simulate.py",
    "tests/foreign/test_own_arm.py",
    "tests/cli/test_record.py",
    "tests/cli/test_excite.py",
    "tests/model/test_third_robot.py",
    "tests/test_packaging.py",
)


def pytest_collection_modifyitems(config, items):
    """Run the files of :data:`LONGEST_FIRST` first, in that order; the rest keep theirs."""
    rank = {name: k for k, name in enumerate(LONGEST_FIRST)}
    root = config.rootpath

    def key(item) -> int:
        path = item.path.relative_to(root).as_posix() if item.path.is_relative_to(root) else ""
        return rank.get(path, len(rank))

    items.sort(key=key)  # stable: the order inside a file and among the other files is kept
