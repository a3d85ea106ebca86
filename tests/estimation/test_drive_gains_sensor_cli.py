"""``sysid fit --drive-gains sensor`` end to end (issue 18).

* A simulated ever6 arm with true K drawn ±15 % off the motors file, and a synthetic link-side
  torque sensor: the true motor torque minus a known motor-side friction, plus noise. The CLI
  recovers each joint's N·K and writes it with std under ``motors[joint].identified``.
* A log without the sensor channel, and the Kinova Gen3's dead joint-7 sensor, are refused
  with one line.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from sysid.acquisition.loads import draw_gain_factors
from sysid.acquisition.simulate import SimSettings, simulate
from sysid.dataset import read_dataset, write_dataset
from sysid.excitation.design import design_excitation
from sysid.model import load_robot
from sysid.model.bundled import robot_dir
from sysid.regressor.friction import DEFAULT_COULOMB_EPS, coulomb_shape

from tests.estimation.kinova_logs import require_kinova
from tests.helpers import assert_one_line_error, run_main

JOINTS = ("l_joint1", "l_joint2", "l_joint4")
SPREAD, TRUTH_SEED = 0.15, 7
FV, FC = 0.4, 0.3  # N·m·s/rad, N·m: motor-side friction the sensor does not see


@pytest.fixture(scope="module")
def sensor_log(tmp_path_factory):
    """A 2-period simulated run at 1 kHz with a synthetic joint-torque channel."""
    robot = load_robot("ever6", joints=list(JOINTS))
    traj = design_excitation(robot, "random", periods=2, seed=2).trajectory
    ds = simulate(robot, traj, SimSettings(rate=1000.0, seed=1, truth_seed=TRUTH_SEED, true_gains=SPREAD)).dataset
    rng = np.random.default_rng(5)
    motor_side = FV * ds.dq + FC * coulomb_shape(ds.dq, DEFAULT_COULOMB_EPS)  # the shape the fit assumes
    sensor = ds.tau_motor_true - motor_side + 0.05 * rng.standard_normal(ds.dq.shape)
    folder = tmp_path_factory.mktemp("sensor")
    path = folder / "run.mcap"
    write_dataset(replace(ds, tau_sensor=sensor), path)
    plain = folder / "plain.mcap"
    write_dataset(ds, plain)
    return robot, path, plain


def test_sensor_channel_round_trip(sensor_log):
    _, path, plain = sensor_log
    ds = read_dataset(path)
    assert "tau_sensor" in ds.channels and ds.tau_sensor.shape == ds.q.shape
    assert read_dataset(plain).tau_sensor is None  # a file without the topic stays readable, channel absent


def test_sensor_drive_gains_cli(sensor_log, tmp_path):
    robot, path, _ = sensor_log
    out, motors_out = tmp_path / "p.json", tmp_path / "m.yaml"
    result = run_main("fit", "ever6", str(path), "--joints", ",".join(JOINTS), "--drive-gains", "sensor",
                      "-o", str(out), "--motors-out", str(motors_out), "--json")
    assert result.returncode == 0, result.stderr
    params = json.loads(out.read_text())
    true = robot.torque_per_amp() * draw_gain_factors(robot, TRUTH_SEED, SPREAD)
    assert np.max(np.abs(true / robot.torque_per_amp() - 1)) > 0.03  # the truth does differ from the file
    for joint, nk in zip(JOINTS, true):
        ident = params["motors"][joint]["identified"]
        err = ident["torque_per_amp"] - nk
        print(joint, nk, ident["torque_per_amp"], ident["torque_per_amp_std"], ident["friction_motor_side"]["fv_per_run"][0])
        assert abs(err) < 3 * ident["torque_per_amp_std"]  # within 3 sigma of what it reports
        assert abs(err) < 0.01 * nk  # and the 1 % bar (measured 0.08-0.39 %, std 0.2-0.33 %)
        fv, fv_std = ident["friction_motor_side"]["fv_per_run"][0], ident["friction_motor_side"]["fv_std_per_run"][0]
        assert abs(fv - FV) < 4 * fv_std  # the motor-side friction separated, within what it reports
    again = load_robot(str(robot_dir("ever6") / "ever6.urdf"), motors=str(motors_out), joints=list(JOINTS))
    np.testing.assert_allclose(again.torque_per_amp(),
                               [params["motors"][j]["identified"]["torque_per_amp"] for j in JOINTS], rtol=1e-12)


def test_sensor_drive_gains_need_the_channel(sensor_log, tmp_path):
    _, _, plain = sensor_log
    result = run_main("fit", "ever6", str(plain), "--joints", ",".join(JOINTS), "--drive-gains", "sensor",
                      "-o", str(tmp_path / "p.json"))
    assert_one_line_error(result, "--joint-torque")
    assert not (tmp_path / "p.json").exists()


def test_kinova_dead_joint_7_refused_through_the_cli(tmp_path):
    folder = require_kinova()
    data = Path(__file__).resolve().parents[1] / "data"  # tests/data: the Kinova mapping and motors files
    out = tmp_path / "p.json"
    result = run_main("fit", str(folder / "gen3_7dof.urdf"), str(folder / "joint_7_trapez.csv.gz"),
                      "--motors", str(data / "kinova_gen3_motors.yaml"),
                      "--mapping", str(data / "kinova_gen3_current.yaml"), "--joint-torque", "Torque{joint}",
                      "--drive-gains", "sensor", "--joints", "joint_7", "-o", str(out),
                      "--json")  # --json: no import notes on stderr, the error line alone
    assert_one_line_error(result, "dead channel")
    assert "joint_7" in result.stderr and not out.exists()
