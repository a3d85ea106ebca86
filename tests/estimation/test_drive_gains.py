"""Drive-gain identification (sysid.estimation.drive_gains, issue 18).

* Global method on the simulator: true K drawn ±15 % off the motors file, one run without and
  one with a known 1 kg load; every gain within 1 % and within 3σ of the truth.
* Sensor method on the Kinova Gen3 real logs: per-joint N·K from current against the joint
  torque sensors; joint 7's dead sensor is refused, not fitted.
"""

from __future__ import annotations

import numpy as np
import pytest

from sysid.acquisition.loads import draw_gain_factors
from sysid.acquisition.simulate import SimSettings, simulate
from sysid.estimation import dataset_normal_equations
from sysid.estimation.drive_gains import global_gains
from sysid.estimation.sensor_gains import gains_from_sensor
from sysid.excitation.design import design_excitation
from sysid.model import load_robot
from sysid.model.payload import Payload
from sysid.regressor import Regressor
from sysid.regressor.friction import FrictionModel
from sysid.signals import Preprocessing

from tests.estimation.kinova_logs import KINOVA_DT, load_kinova, require_kinova, urdf_torque

SPREAD = 0.15  # the issue's ±15 % true-gain range
#: Log rate [Hz] of the global-method runs: at 100 Hz the gains are within 3σ but their std is up
#: to 1.6 % on vsa_torso's elbow (measured 1.7 % off); ten times the samples of 1 kHz bring the
#: std to ~0.5 %, so the 1 % bar is a test of the estimator, not of luck.
RATE = 1000.0


@pytest.mark.parametrize("name", ["ever6", pytest.param("vsa_torso", marks=pytest.mark.slow)])  # default cost
def test_global_gains_with_a_known_payload(name):
    full = load_robot(name)
    robot = full.select(full.joints[: full.dof // 2])  # one arm: the load acts on all its joints
    link = robot.link_names[-1]
    load = Payload(link, 1.0, np.array([0.05, 0.0, 0.05]))  # off every joint axis: it loads each joint
    traj = design_excitation(robot, "random", periods=3, seed=2).trajectory
    truth_seed = 7
    reg = Regressor(robot, FrictionModel.uniform(robot.joints, ("fv", "fc", "Ia")))  # no known torque: see module
    nes = []
    for seed, payload in ((1, None), (2, load)):
        ds = simulate(robot, traj, SimSettings(rate=RATE, seed=seed, truth_seed=truth_seed, true_gains=SPREAD,
                                               payload=payload)).dataset
        nes.append(dataset_normal_equations(reg, ds, Preprocessing.default_for(ds.dt), ds.dt))
    load_phi = np.zeros(reg.n_params)
    k = robot.link_names.index(link)
    load_phi[10 * k:10 * k + 10] = load.phi()
    nominal = robot.torque_per_amp()
    gains = global_gains([nes[0]], [nes[1]], load_phi, nominal)
    true = nominal * draw_gain_factors(robot, truth_seed, SPREAD)
    est = np.array([g.torque_per_amp for g in gains.joints])
    std = np.array([g.std for g in gains.joints])
    print(f"{name}: N·K true {np.round(true, 4)}, identified {np.round(est, 4)} ± {np.round(std, 4)}, "
          f"error {np.round(100 * (est / true - 1), 3)} %, z {np.round((est - true) / std, 2)}")
    assert np.max(np.abs(true / nominal - 1)) > 0.03  # the truth does differ from the motors file
    assert np.all(np.abs(est / true - 1) < 0.01)  # the bar: within 1 %
    assert np.all(np.abs(est - true) < 3 * std)  # and within 3 sigma


def test_global_gains_refuse_joints_the_load_does_not_carry():
    robot = load_robot("ever6")  # two arms, the load on the left one only
    link = robot.link_names[robot.dof // 2 - 1]
    reg = Regressor(robot, FrictionModel.uniform(robot.joints, ("fv", "fc", "Ia")))
    traj = design_excitation(robot, "random", periods=1, seed=2).trajectory
    load = Payload(link, 1.0)
    nes = []
    for payload in (None, load):
        ds = simulate(robot, traj, SimSettings(seed=3, true_gains=SPREAD, payload=payload)).dataset
        nes.append(dataset_normal_equations(reg, ds, Preprocessing.default_for(ds.dt), ds.dt))
    load_phi = np.zeros(reg.n_params)
    k = robot.link_names.index(link)
    load_phi[10 * k:10 * k + 10] = load.phi()
    gains = global_gains([nes[0]], [nes[1]], load_phi, robot.torque_per_amp())
    refused = [g.joint for g in gains.joints if g.refused]
    assert refused == [j for j in robot.joints if j.startswith("r_")]
    assert all(g.torque_per_amp is not None for g in gains.joints if g.joint.startswith("l_"))


def test_sensor_gains_recover_a_synthetic_drive():
    """Current from a known N·K with motor-side friction and rotor inertia, white sensor noise."""
    rng = np.random.default_rng(0)
    dt, n_s = 0.001, 20000
    t = np.arange(n_s) * dt
    dq = np.column_stack([np.sin(2 * np.pi * 0.3 * t) + 0.5 * np.sin(2 * np.pi * 1.1 * t)])
    ddq = np.gradient(dq, dt, axis=0)
    tau = 5.0 * np.sin(2 * np.pi * 0.2 * t)[:, None] + 2.0
    nk, ia, fv, fc, fo = 9.0, 0.3, 0.8, 1.2, 0.1
    current = (tau + ia * ddq + fv * dq + fc * np.tanh(dq / 0.01) + fo) / nk
    sensor = tau + 0.05 * rng.standard_normal(tau.shape)
    gains = gains_from_sensor(current, sensor, dq, dt, ["j"], coulomb_eps=0.01, cutoff_hz=20.0)
    g = gains.joints[0]
    print(f"synthetic: N·K {g.torque_per_amp:.5f} ± {g.std:.5f} (true {nk})")
    assert abs(g.torque_per_amp - nk) < 3 * g.std  # unbiased with the std it reports
    assert g.std < 0.01 * nk  # and a 20 s run pins it well below 1 %
    assert abs(g.friction["fv_per_run"][0] - fv) < 4 * g.friction["fv_std_per_run"][0] + 1e-3


KINOVA_RUNS = ("RunTrajectory1", "Trajectory1", "RecordTrajectory_quadratic",
               *(f"joint_{k}_trapez" for k in range(1, 8)))


def kinova_sensor_gains(runs=KINOVA_RUNS, per_run=True):
    """The sensor method on Kinova identification runs (all of them: the README's table)."""
    logs = [load_kinova(name) for name in runs]
    cat = {k: np.concatenate([log[k] for log in logs]) for k in ("q", "current", "torque", "dq")}
    nominal = np.array([9.13] * 4 + [5.85] * 3)  # the controller's TorqueCur factor (README of the logs)
    return gains_from_sensor(cat["current"], cat["torque"], cat["dq"], KINOVA_DT,
                             [f"joint_{k}" for k in range(1, 8)], nominal=nominal,
                             segments=[len(log["q"]) for log in logs], q=cat["q"], model_torque=urdf_torque(),
                             run_names=list(runs), friction_per_run=per_run)


def test_kinova_gains_from_the_torque_sensors():
    """The README's table: IV estimates inside the forward/reverse bracket; joints 1 and 7 refused."""
    require_kinova()
    gains = kinova_sensor_gains()
    for g in gains.joints:
        print(g.joint, g.torque_per_amp, g.std, g.rmse, g.forward, g.reverse, g.refused)
    for note in gains.notes:
        print(note)
    dead = gains.gain("joint_7")
    assert dead.torque_per_amp is None and "dead channel" in dead.refused and "\n" not in dead.refused
    # joint 1's sensor reads about 1/8 of what the current and the URDF's inertia say: refused
    assert gains.gain("joint_1").torque_per_amp is None and "calibration" in gains.gain("joint_1").refused
    # Trajectory1 (every sensor flat) is left out of every joint's fit, not averaged in as zeros
    assert all("Trajectory1" in n for n in gains.notes if "left out" in n)
    fitted = [gains.gain(f"joint_{k}") for k in range(2, 7)]
    for g in fitted:
        assert g.torque_per_amp is not None and g.std < 0.1 * g.torque_per_amp  # std below 10 %
        # errors in both signals: the forward slope is pulled low, the reverse high; the
        # instrumented estimate lies between them (it would not if the instrument were biased)
        assert g.forward < g.torque_per_amp < g.reverse
        assert 0.5 < g.torque_per_amp / g.nominal < 2.0


@pytest.mark.slow
def test_kinova_identified_gains_on_the_validation_runs():
    """README's held-out numbers: the identified K predict the held-out sensor torque from the
    current better than the controller's factor (drive model alone); the arm fits are reported."""
    require_kinova()
    from tests.estimation.kinova_heldout import drive_model_heldout, heldout_comparison

    drive = drive_model_heldout()
    for label, entry in drive.items():
        print("drive model", label, entry)
    best = drive["identified"]["rmse_joints_2_6"]
    assert all(best < drive[k]["rmse_joints_2_6"] for k in ("controller", "forward", "reverse"))
    arm = heldout_comparison()
    for label in ("sensor", "current_nominal_K", "current_identified_K", "current_identified_K_and_motor_friction"):
        print("arm", label, arm[label])
    # with the dead channels (Trajectory1) left out, the sensor-based arm fit predicts best
    assert all(arm["sensor"]["rmse_total"] < v["rmse_total"] for k, v in arm.items()
               if k.startswith("current") and isinstance(v, dict))
