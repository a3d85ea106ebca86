"""Shared fixtures: the bundled robots."""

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
def vsa_torso():
    """The bundled vsa_torso, all 8 joints identified."""
    return load_robot("vsa_torso")


#: The default suite's longest files, longest first (seconds per file measured with
#: ``--durations`` in the two-process run, 2026-12-22: 74, 56, 52, 31, 26, 19, 19, 17, 16, 13).
#: ``--dist loadfile`` hands whole files to the two workers in collection order
#: (``--no-loadscope-reorder``); starting with these leaves only short files for the end, so
#: neither worker idles while the other finishes a long one (xdist's own order, most tests
#: first, put these few-test files last).
LONGEST_FIRST = (
    "tests/cli/test_demo_report.py",
    "tests/integration/test_identification.py",
    "tests/excitation/test_safety_property.py",
    "tests/validation/test_scenarios.py",
    "tests/test_packaging.py",
    "tests/test_notebooks.py",
    "tests/cli/test_excite.py",
    "tests/integration/test_vsa_torso_loop.py",
    "tests/bench/test_bench.py",
    "tests/report/test_figures.py",
)


def pytest_collection_modifyitems(config, items):
    """Run the files of :data:`LONGEST_FIRST` first, in that order; the rest keep theirs."""
    rank = {name: k for k, name in enumerate(LONGEST_FIRST)}
    root = config.rootpath

    def key(item) -> int:
        path = item.path.relative_to(root).as_posix() if item.path.is_relative_to(root) else ""
        return rank.get(path, len(rank))

    items.sort(key=key)  # stable: the order inside a file and among the other files is kept
