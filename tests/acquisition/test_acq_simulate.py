"""Simulated recordings: N·K·I equals the true inverse dynamics within the current noise."""

from __future__ import annotations

import numpy as np
import pytest

from sysid.acquisition import (
    ExternalTorque,
    PlantConfig,
    SimSettings,
    TorqueEvent,
    iter_simulation,
    make_plant,
    parse_tau_ext,
    simulate,
    sine_trajectory,
)
from sysid.errors import InputError, LimitViolationError
from sysid.regressor import Regressor


@pytest.fixture(scope="module")
def run(ever6):
    """10 s at 100 Hz with a pulse and a step of external torque."""
    traj = sine_trajectory(ever6, 10.0, rate=200.0)
    ext = parse_tau_ext(["pulse:r_joint1:2.5:3.0:1.0", "step:l_joint4:-1.0:6.0"], ever6.joints)
    return simulate(ever6, traj, SimSettings(seed=4), ext)


def test_torque_from_current_matches_true_inverse_dynamics(ever6, run):
    ds = run.dataset
    meta = ds.metadata
    reg = Regressor(ever6)
    assert meta["truth"]["parameters"]["names"] == list(reg.names)
    phi = np.array(meta["truth"]["parameters"]["values"])
    offset = np.array([meta["truth"]["friction_offset"][j] for j in ds.names])
    model = reg.torque(run.q_true, run.dq_true, run.ddq_true, phi) + offset - ds.tau_ext_true
    residual = ds.tau - model
    floor = np.array(meta["torque_noise_floor_Nm"])
    rms = np.sqrt((residual**2).mean(axis=0))
    # the residual is the current noise and rounding alone: with N = 1001 samples the RMS
    # estimate scatters by 1/sqrt(2N) = 2.2 % (1σ), so 10 % of the floor is ~4.5σ
    assert np.all(np.abs(rms / floor - 1.0) < 0.10), rms / floor
    # mean: σ/sqrt(N) = 3.2 % of the floor (1σ); 15 % is ~4.7σ
    assert np.all(np.abs(residual.mean(axis=0)) < 0.15 * floor)
    # the external torque was really there and is logged with its sign
    j = ds.names.index("r_joint1")
    assert ds.tau_ext_true[:, j].max() == 2.5 and ds.tau_ext_true[:, ds.names.index("l_joint4")].min() == -1.0


def test_dataset_channels_and_eq6(ever6, run):
    ds = run.dataset
    assert ds.names == ever6.joints and ds.dt == pytest.approx(0.01)
    assert ds.t[0] == 0.0 and ds.t[-1] == pytest.approx(10.0)
    np.testing.assert_array_equal(ds.tau, ds.current * ever6.torque_per_amp())  # eq. 6, same operation
    assert ds.q_ref is not None and ds.dq_ref is not None and ds.tau_motor_true is not None
    # position loop tracks the reference: within 0.5 deg (the external pulse makes the largest error)
    assert np.degrees(np.abs(ds.q_ref - run.q_true).max()) < 0.5


def test_same_seeds_bit_identical_different_seed_same_truth(ever6, traj6):
    a = simulate(ever6, traj6, SimSettings(seed=1)).dataset
    b = simulate(ever6, traj6, SimSettings(seed=1)).dataset
    c = simulate(ever6, traj6, SimSettings(seed=2)).dataset
    d = simulate(ever6, traj6, SimSettings(seed=1, truth_seed=99)).dataset
    for ch in ("t", *a.channels):
        assert np.array_equal(getattr(a, ch), getattr(b, ch)), ch
    # other noise seed: same true motion and torques, other current noise
    for ch in ("q", "dq", "q_ref", "tau_motor_true"):
        assert np.array_equal(getattr(a, ch), getattr(c, ch)), ch
    assert not np.array_equal(a.current, c.current)
    assert a.metadata["truth"] == c.metadata["truth"]
    # other truth seed: other robot
    assert a.metadata["truth"]["parameters"]["values"] != d.metadata["truth"]["parameters"]["values"]
    assert not np.array_equal(a.tau_motor_true, d.tau_motor_true)


def test_log_rate_only_subsamples_the_same_run(ever6, traj6):
    fast = simulate(ever6, traj6, SimSettings(rate=1000.0)).dataset
    slow = simulate(ever6, traj6, SimSettings(rate=100.0)).dataset
    assert fast.n_samples == 6001 and slow.n_samples == 601
    for ch in ("q", "dq", "current", "tau_motor_true"):
        # the drivers tick at 1 kHz either way; the log takes every 10th tick
        assert np.array_equal(getattr(fast, ch)[::10], getattr(slow, ch)), ch


def test_block_size_does_not_change_the_run(ever6, traj6):
    settings = SimSettings()
    a = list(iter_simulation(make_plant(ever6, settings), traj6, settings, block_samples=7))
    b = list(iter_simulation(make_plant(ever6, settings), traj6, settings, block_samples=100))
    cat = lambda blocks, k: np.concatenate([getattr(x, k) for x in blocks])  # noqa: E731
    for key in ("t", "q", "current", "ddq_true"):
        assert np.array_equal(cat(a, key), cat(b, key))


def test_vsa_torso_runs_at_the_seed_001_rate(vsa_torso):
    traj = sine_trajectory(vsa_torso, 3.0, rate=125.0)
    ds = simulate(vsa_torso, traj, SimSettings(rate=125.0)).dataset
    assert ds.dt == pytest.approx(0.008) and ds.n_samples == 376
    assert np.isfinite(ds.tau).all()


def test_rate_must_divide_the_driver_rate():
    for bad in (0.0, -5.0, 300.0, 2000.0, float("nan")):
        with pytest.raises(InputError, match="rate"):
            SimSettings(rate=bad)
    assert SimSettings(rate=500.0, plant=PlantConfig(driver_rate=2000.0)).ticks_per_sample == 4


def test_trajectory_checks(ever6, traj6):
    from sysid.acquisition import Trajectory

    short = Trajectory(traj6.t[:2] * 0.01, traj6.q[:2], traj6.dq[:2], traj6.ddq[:2], traj6.joints)
    with pytest.raises(InputError, match="shorter than one log period"):
        simulate(ever6, short)
    out = Trajectory(traj6.t, traj6.q + 3.0, traj6.dq, traj6.ddq, traj6.joints)
    with pytest.raises(LimitViolationError, match="outside its range"):
        simulate(ever6, out)


def test_external_torque_sampling():
    ext = ExternalTorque(("a", "b"), (TorqueEvent("a", 1.0, 0.5), TorqueEvent("b", -2.0, 0.2, 0.1)))
    got = ext.sample(np.array([0.0, 0.2, 0.25, 0.3, 0.5, 9.0]))
    assert got[:, 0].tolist() == [0.0, 0.0, 0.0, 0.0, 1.0, 1.0]
    assert got[:, 1].tolist() == [0.0, -2.0, -2.0, 0.0, 0.0, 0.0]  # [T0, T0 + WIDTH)
