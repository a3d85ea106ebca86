"""The steppable plant: exact dynamics identity, sensors, τ_ext sign, saturation, holding."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from sysid.acquisition import PlantConfig, SensorModel, SimulatedRobot, TruthPerturbation, draw_true_robot
from sysid.errors import InputError
from sysid.regressor import Regressor

_PERFECT = SensorModel(current_noise=0.0, current_resolution=0.0, encoder_counts=16384)


def _run(plant: SimulatedRobot, q0: np.ndarray, ticks: int, ext=None, q_ref=None):
    plant.reset(q0)
    out = []
    for k in range(ticks):
        tau = None if ext is None else ext(k * plant.dt)
        meas = plant.step(q0 if q_ref is None else q_ref(k * plant.dt), None, None, tau)
        out.append((meas, plant.last))
    return out


def _mid(robot) -> np.ndarray:
    lim = robot.limit_arrays()
    return 0.5 * (lim["lower"] + lim["upper"])


def test_step_obeys_the_true_dynamics_exactly(ever6):
    """RNEA_true(q, dq, ddq) + τ_f(dq) = τ_motor + τ_ext at every tick (noise-free current)."""
    plant = SimulatedRobot(ever6, config=PlantConfig(sensors=_PERFECT), truth_seed=5)
    q0 = _mid(ever6)
    ref = lambda t: q0 + 0.3 * np.sin(2.0 * np.pi * 0.7 * t) * np.sin(np.pi * min(t, 0.5)) ** 2  # noqa: E731
    ext = lambda t: np.array([0.0, 0.0, 0.0, 1.5 if t > 0.2 else 0.0, 0.0, -0.7])  # noqa: E731
    rows = _run(plant, q0, 800, ext, ref)
    reg = Regressor(ever6)
    truth = plant.truth
    q = np.array([r[1].q for r in rows])
    dq = np.array([r[1].dq for r in rows])
    ddq = np.array([r[1].ddq for r in rows])
    tau_m = np.array([r[1].tau_motor for r in rows])
    tau_e = np.array([r[1].tau_ext for r in rows])
    current = np.array([r[0].current for r in rows])
    lhs = reg.torque(q, dq, ddq, truth.parameters) + truth.offset
    # the ABA acceleration inverted by the regressor: agreement to rounding, 1e-9 N·m
    np.testing.assert_allclose(lhs, tau_m + tau_e, atol=1e-9)
    # eq. 6 without noise: N·K·I is the motor torque (division then multiplication: 1e-12)
    np.testing.assert_allclose(current * ever6.torque_per_amp(), tau_m, rtol=1e-12, atol=1e-12)
    assert np.abs(dq).max() > 0.1  # it really moved


def test_sensors_encoder_and_velocity(ever6):
    plant = SimulatedRobot(ever6, truth_seed=5)
    q0 = _mid(ever6)
    rows = _run(plant, q0, 600, q_ref=lambda t: q0 + 0.2 * np.sin(3.0 * t) * min(t, 1.0))
    res = plant.encoder_resolution
    q_meas = np.array([r[0].q for r in rows])
    q_true = np.array([r[1].q for r in rows])
    # encoder rounding: at most half a count (plus 1e-15 rad of float rounding)
    assert np.all(np.abs(q_meas - q_true) <= res / 2 + 1e-15)
    # counts are integers
    np.testing.assert_allclose(q_meas / res, np.round(q_meas / res), atol=1e-6)
    dq_meas = np.array([r[0].dq for r in rows])[1:]
    dq_true = np.array([r[1].dq for r in rows])[1:]
    ddq = np.array([r[1].ddq for r in rows])
    # backward difference: quantisation (one count per tick) + half a tick of acceleration
    bound = res / plant.dt + 0.5 * plant.dt * np.abs(ddq).max(axis=0) * 1.5
    assert np.all(np.abs(dq_meas - dq_true) <= bound)


def test_current_noise_statistics_and_quantisation(ever6):
    sensors = SensorModel(current_noise=0.03, current_resolution=0.001)
    plant = SimulatedRobot(ever6, config=PlantConfig(sensors=sensors), seed=3)
    rows = _run(plant, _mid(ever6), 3000)
    current = np.array([r[0].current for r in rows])
    tau_m = np.array([r[1].tau_motor for r in rows])
    err = current - tau_m / ever6.torque_per_amp()
    # quantised to whole milliamperes (1e-9 A of float slack)
    np.testing.assert_allclose(current * 1000, np.round(current * 1000), atol=1e-9)
    # 3000 samples: std estimate within ±1.3 % (1σ); 5 % is ~4σ
    assert np.allclose(err.std(axis=0), sensors.current_std_effective, rtol=0.05)
    assert np.all(np.abs(err.mean(axis=0)) < 4 * sensors.current_std_effective / np.sqrt(3000))


def test_positive_external_torque_pushes_towards_plus_q(ever6):
    """DESIGN.md sign: τ_ext > 0 moves the joint in +q until the drivers push back."""
    plant = SimulatedRobot(ever6, truth_seed=5)
    q0 = _mid(ever6)
    j = ever6.joints.index("r_joint1")
    push = np.zeros(ever6.dof)
    push[j] = 3.0
    rows = _run(plant, q0, 400, ext=lambda t: push if 0.1 <= t < 0.3 else np.zeros(ever6.dof))
    q = np.array([r[1].q for r in rows])
    tau_m = np.array([r[1].tau_motor for r in rows])
    during = slice(120, 300)
    assert (q[during, j] - q0[j]).min() > 0.0  # pushed along +q
    assert tau_m[during, j].mean() < tau_m[:100, j].mean() - 2.0  # the driver resists with about -3 N·m


def test_motor_torque_saturates_at_the_current_limit(ever6):
    plant = SimulatedRobot(ever6, config=PlantConfig(sensors=_PERFECT), truth_seed=5)
    q0 = _mid(ever6)
    push = np.full(ever6.dof, -60.0)  # far beyond N·K·I_max (30 N·m, 14.6 N·m)
    rows = _run(plant, q0, 200, ext=lambda t: push)
    tau_m = np.array([r[1].tau_motor for r in rows])
    sat = np.array([r[1].saturated for r in rows])
    limit = plant.torque_limit
    assert np.all(np.abs(tau_m) <= limit + 1e-12)
    assert sat[-1].all() and np.allclose(tau_m[-1], limit)
    current = np.array([r[0].current for r in rows])
    assert np.all(np.abs(current) <= np.array([m.current_limit for m in ever6.motors]) + 1e-12)


def test_holding_pose_at_rest(ever6):
    """With the integrals preloaded (hold=True) the arm stays where it starts."""
    plant = SimulatedRobot(ever6, truth_seed=5)
    q0 = _mid(ever6)
    rows = _run(plant, q0, 500)
    q = np.array([r[1].q for r in rows])
    # a few encoder counts of limit cycling at most (res = 3.8e-6 rad)
    assert np.abs(q - q0).max() < 1e-4
    plant.reset(q0, hold=False)
    drift = max(np.abs(plant.step(q0).q - q0).max() for _ in range(100))
    assert drift > 1e-3  # without the preload the arm sags first


def test_reset_restarts_noise_and_noise_never_feeds_back(ever6):
    q0 = _mid(ever6)
    a = SimulatedRobot(ever6, seed=1, truth_seed=5)
    b = SimulatedRobot(ever6, seed=2, truth_seed=5)
    ra, rb = _run(a, q0, 200), _run(b, q0, 200)
    same_motion = all(np.array_equal(x[1].q, y[1].q) and np.array_equal(x[1].tau_motor, y[1].tau_motor)
                      for x, y in zip(ra, rb))
    assert same_motion
    assert not all(np.array_equal(x[0].current, y[0].current) for x, y in zip(ra, rb))
    again = _run(a, q0, 200)
    assert all(np.array_equal(x[0].current, y[0].current) for x, y in zip(ra, again))


def test_automatic_substeps_follow_the_friction_stiffness(ever6):
    stiff = draw_true_robot(ever6, 5, TruthPerturbation(0.2, 3.0, 0.3))
    default = SimulatedRobot(ever6, stiff)
    assert 1 <= default.substeps <= 2  # ever6 at 1 kHz: dt·(fv + fc/eps)/λ_min(M) ≈ 0.7 .. 1.2
    fine = SimulatedRobot(ever6, stiff, PlantConfig(coulomb_eps=0.001))
    assert fine.substeps >= 5 * default.substeps  # ten times stiffer friction near zero velocity
    assert SimulatedRobot(ever6, stiff, PlantConfig(substeps=3)).substeps == 3


def test_time_and_state(ever6):
    plant = SimulatedRobot(ever6)
    q0 = _mid(ever6)
    plant.reset(q0, t0=2.0)
    m = plant.step(q0)
    assert m.t == 2.0 and plant.time == pytest.approx(2.001) and plant.ticks == 1
    q, dq = plant.state
    assert q.shape == dq.shape == (ever6.dof,)
    g = plant.gravity(q0)
    np.testing.assert_allclose(g, pin.computeGeneralizedGravity(plant.truth.model, plant.truth.model.createData(), q0))


def test_bad_inputs(ever6):
    with pytest.raises(InputError):
        PlantConfig(driver_rate=50.0)
    with pytest.raises(InputError):
        PlantConfig(coulomb_eps=0.0)
    with pytest.raises(InputError):
        SensorModel(encoder_counts=-1)
    with pytest.raises(InputError):
        SimulatedRobot(ever6, seed=-3)
    plant = SimulatedRobot(ever6)
    with pytest.raises(InputError):
        plant.reset(np.zeros(3))


def test_derivative_filter_removes_encoder_count_jitter(ever6):
    """Without the D-term low-pass, one-count velocity steps put kd·res/dt jitter into τ_motor."""
    from sysid.acquisition import ControllerGains

    q0 = _mid(ever6)
    ramp = lambda t: q0 + 0.05 * t  # noqa: E731  slow motion: the encoder keeps stepping
    jitter = {}
    for cut in (None, 50.0):
        probe = SimulatedRobot(ever6, truth_seed=5)
        gains = ControllerGains.tuned(probe.gains.kff_acc, probe.gains.kff_vel, 5.0, derivative_filter_hz=cut)
        plant = SimulatedRobot(ever6, truth_seed=5, gains=gains)
        rows = _run(plant, q0, 1000, q_ref=ramp)
        tau = np.array([r[1].tau_motor for r in rows])[200:]
        jitter[cut] = np.sqrt((np.diff(tau, axis=0) ** 2).mean())
    # the tick-to-tick torque change shrinks several-fold with the 50 Hz filter
    assert jitter[50.0] < 0.5 * jitter[None]
    with pytest.raises(InputError):
        ControllerGains.tuned(np.ones(2), np.ones(2), 5.0, derivative_filter_hz=0.0)


def test_coloured_noise_keeps_its_std_and_the_lag_is_applied_before_it(ever6):
    """AR(1) noise: stationary std σ and lag-1 correlation ρ; the current lag acts on the true current."""
    from sysid.acquisition.sensors import CurrentLag

    sensors = SensorModel(current_noise=0.03, current_resolution=0.0, current_lag_s=2e-3, noise_color=0.9)
    plant = SimulatedRobot(ever6, config=PlantConfig(sensors=sensors), seed=4)
    mid = _mid(ever6)
    rows = _run(plant, mid, 3000, q_ref=lambda t: mid + 0.05 * np.sin(2 * np.pi * 0.5 * t))
    current = np.array([r[0].current for r in rows])
    true = np.array([r[1].tau_motor for r in rows]) / ever6.torque_per_amp()
    lag = CurrentLag(2e-3, plant.dt)
    err = current - np.array([lag(row) for row in true])
    # 6 joints x 3000 ticks at rho 0.9: ~950 independent samples, std within ±2.3 % (1σ); 8 % is 3.5σ
    assert err.std() == pytest.approx(0.03, rel=0.08)
    corr = np.sum(err[1:] * err[:-1]) / np.sum(err[:-1] ** 2)
    assert corr == pytest.approx(0.9, abs=0.03)  # the lag-1 estimate's std is sqrt((1 - rho²)/N) ~ 0.003 here
