"""Sensors: resolution and noise floor (eq. 6 itself: tests/model/test_drives_and_motors.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sysid.acquisition import SensorModel
from sysid.errors import InputError


def test_noise_floor_and_resolutions(ever6):
    s = SensorModel(current_noise=0.02, current_resolution=0.001, encoder_counts=16384)
    assert s.current_std_effective == pytest.approx(math.sqrt(0.02**2 + 0.001**2 / 12))
    floor = s.torque_noise_floor(ever6.torque_per_amp())
    np.testing.assert_allclose(floor, ever6.torque_per_amp() * s.current_std_effective)
    res = s.encoder_resolution(np.array([100.0]))
    assert res[0] == pytest.approx(2 * math.pi / (16384 * 100))
    meta = s.as_dict(ever6)
    assert set(meta["torque_noise_floor_Nm"]) == set(ever6.joints)
    assert SensorModel(encoder_counts=0).encoder_resolution(np.array([100.0]))[0] == 0.0


@pytest.mark.parametrize(
    "kwargs", [{"current_noise": -1.0}, {"current_resolution": float("nan")}, {"encoder_counts": 1.5}]
)
def test_bad_sensor_settings(kwargs):
    with pytest.raises(InputError):
        SensorModel(**kwargs)
