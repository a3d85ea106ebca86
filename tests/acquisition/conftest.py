"""Fixtures of the acquisition tests (the robots ``ever6`` and ``vsa_torso`` come from tests/conftest.py)."""

from __future__ import annotations

import pytest

from sysid.acquisition import Trajectory, sine_trajectory


@pytest.fixture(scope="session")
def traj6(ever6) -> Trajectory:
    """6 s smooth multi-sine on ever6's identified joints, knots at 200 Hz, starting at rest."""
    return sine_trajectory(ever6, 6.0, rate=200.0)
