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
