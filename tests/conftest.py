"""Shared fixtures: the bundled robots."""

from __future__ import annotations

import pytest

from sysid.model import load_robot


@pytest.fixture(scope="session")
def ever6():
    """The bundled ever6 with its default identified joints."""
    return load_robot("ever6")


@pytest.fixture(scope="session")
def vsa_torso():
    """The bundled vsa_torso, all 8 joints identified."""
    return load_robot("vsa_torso")
