"""Fixtures shared by the estimation tests."""

from __future__ import annotations

import pytest

from sysid.dataset import write_dataset
from sysid.regressor import Regressor

from tests.helpers import synthetic_dataset


@pytest.fixture()
def short_log(ever6, tmp_path):
    """A 12 s, 100 Hz ever6 training log (nominal parameters plus noise) as a dataset MCAP."""
    path = tmp_path / "train.mcap"
    write_dataset(synthetic_dataset(ever6, Regressor(ever6).nominal(), seconds=12.0, seed=4), path)
    return path
