"""Sensors: resolution and noise floor (eq. 6 itself: tests/model/test_drives_and_motors.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sysid.acquisition import SensorModel
from sysid.acquisition.sensors import CurrentLag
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


@pytest.mark.parametrize("kwargs", [{"current_lag_s": -1e-3}, {"current_lag_s": float("inf")}, {"current_lag_s": 2.0},
                                    {"noise_color": 1.0}, {"noise_color": -0.1}, {"noise_color": float("nan")}])
def test_bad_fault_settings(kwargs):
    with pytest.raises(InputError, match="--current-lag-ms|--noise-color"):
        SensorModel(**kwargs)


def test_current_lag_delays_a_ramp_by_its_group_delay():
    """A unit-gain LTI filter follows a ramp exactly its 0 Hz group delay behind, once settled."""
    dt, tau_c = 1e-3, 2e-3
    sensors = SensorModel(current_lag_s=tau_c)
    delay = sensors.current_lag_delay(dt)
    assert delay == pytest.approx(tau_c + dt**2 / (12 * tau_c), rel=1e-4)  # the series' next term is dt^4/tau_c^3/720
    lag = CurrentLag(tau_c, dt)
    k = np.arange(200, dtype=float)
    out = np.array([lag(np.array([0.5 * x]))[0] for x in k])
    # after 100 ticks (50 time constants) the transient is exp(-50): the ramp's value delay/dt ticks back
    np.testing.assert_allclose(out[100:], 0.5 * (k[100:] - delay / dt), rtol=0, atol=1e-12)


def test_current_lag_of_a_slow_sine_is_its_delay():
    """At 1 Hz a 2 ms lag is a gain of 1 to 1e-4 and a phase of 2π·f·τ_c (to (ω τ_c)³ / 3 relative)."""
    dt, tau_c, f = 1e-3, 2e-3, 1.0
    lag = CurrentLag(tau_c, dt)
    t = np.arange(0, 3.0, dt)
    out = np.array([lag(np.array([np.sin(2 * np.pi * f * s)]))[0] for s in t])
    delay = SensorModel(current_lag_s=tau_c).current_lag_delay(dt)
    late = t > 1.0
    # the first-order lag's phase arctan(ωτ) differs from ωτ by (ωτ)^3/3 = 5e-7 rad; its gain from 1 by 8e-5
    np.testing.assert_allclose(out[late], np.sin(2 * np.pi * f * (t[late] - delay)), atol=2e-4)
    assert CurrentLag(0.0, dt)(np.array([1.5]))[0] == 1.5  # no lag: the reading itself


def test_fault_settings_are_described(ever6):
    meta = SensorModel(current_lag_s=2e-3, noise_color=0.9).as_dict(ever6)
    assert meta["current_lag_time_constant_s"] == 2e-3
    assert meta["current_lag_cutoff_hz"] == pytest.approx(1 / (2 * np.pi * 2e-3))
    assert meta["noise_color_ar1"] == 0.9 and "AR(1)" in meta["noise_model"]
    plain = SensorModel().as_dict(ever6)
    assert plain["current_lag_model"] == "none" and plain["noise_model"] == "white Gaussian"
