"""The paper's experiments in simulation: qualitative results of Fig. 9, 14 vs 15 and 20, the
closed loop's timing and the scenarios' goals (sysid.scenarios), and observer replays (sysid.validation)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sysid.acquisition import PlantConfig, SensorModel, SimulatedRobot
from sysid.dataset import read_dataset
from sysid.model import load_robot
from sysid.runtime.admittance import AdmittanceJoint, VariableAdmittance
from sysid.runtime.dynamics import RigidBodyModel
from sysid.runtime.loop import run_interaction
from sysid.runtime.observer import MomentumObserver, ObserverGains
from sysid.scenarios import ScenarioSpec, run_scenario
from sysid.validation import run_replay
from sysid_cli.app import main

from tests.shared_runs import ever6_paper_run


@pytest.fixture(scope="module")
def identified(tmp_path_factory, shared_root):
    """excite (paper preset) -> record (train, free motion: the validation log, and one with a pulse of
    external torque) -> fit; all but the pushed log shared with tests/integration/test_identification.py."""
    folder = ever6_paper_run(shared_root, tmp_path_factory.mktemp("loop"))
    (folder / "val.mcap").rename(folder / "free.mcap")
    assert main(["record", "ever6", str(folder / "traj.csv"), "-o", str(folder / "pushed.mcap"), "-q",
                 "--seed", "2", "--tau-ext", "pulse:r_joint4:2.0:8.0:3.0"]) == 0
    return folder


def _spec(folder, **kw):
    return ScenarioSpec(model="params", params=str(folder / "params.json"), **kw)


def test_fig9_alpha_stops_the_arm_near_the_bounds(identified):
    on_run = run_scenario(_spec(identified, name="alpha", alpha=True))
    off_run = run_scenario(_spec(identified, name="alpha", alpha=False))
    on, off = on_run.metrics, off_run.metrics
    assert on_run.goal.met and off_run.goal is None  # without α it is the comparison run
    print(f"overshoot with α {on['overshoot_upper_deg']:.1f}/{on['overshoot_lower_deg']:.1f} deg, "
          f"without {off['overshoot_upper_deg']:.1f}/{off['overshoot_lower_deg']:.1f} deg (upper/lower)")
    assert on["overshoot_upper_deg"] < 0.5 * off["overshoot_upper_deg"]
    assert on["overshoot_lower_deg"] < 0.5 * off["overshoot_lower_deg"]
    assert on["overshoot_upper_deg"] < 5.0 and on["overshoot_lower_deg"] < 5.0  # "stops near the bounds"


def test_fig14_vs_15_variable_reference_lowers_the_torque(identified):
    variable_run = run_scenario(_spec(identified, name="handshake", reference="variable"))
    fixed_run = run_scenario(_spec(identified, name="handshake", reference="fixed"))
    variable, fixed = variable_run.metrics, fixed_run.metrics
    print("handshake goal:", variable_run.goal.text())
    assert variable_run.goal.met and fixed_run.goal is None
    v, f = variable["mean_abs_tau_ext_after_pose_change"], fixed["mean_abs_tau_ext_after_pose_change"]
    print(f"mean |tau_ext| after the pose change: variable {v:.3f} N·m, fixed {f:.3f} N·m")
    assert v < 0.95 * f
    # the variable reference followed the lowered hand (joint 4: 60° -> toward 40°)
    assert variable["final_reference_deg"]["r_joint4"] < 55.0
    assert set(variable["phase_extents_after"]["r_joint1"]) == {"theta_deg", "dtheta_deg_s"}


def test_fig20_larger_target_larger_modification(identified):
    wide_run = run_scenario(_spec(identified, name="hug", target_width=0.5))
    narrow_run = run_scenario(_spec(identified, name="hug", target_width=0.3))
    assert wide_run.goal.met and narrow_run.goal.met, (wide_run.goal.text(), narrow_run.goal.text())
    wide = wide_run.metrics["final_modification_deg"]
    narrow = narrow_run.metrics["final_modification_deg"]
    print("final modification [deg] 0.5 m:", {k: round(v, 1) for k, v in wide.items()})
    print("final modification [deg] 0.3 m:", {k: round(v, 1) for k, v in narrow.items()})
    assert sum(wide.values()) > 1.5 * sum(narrow.values())
    for side in "lr":
        assert wide[f"{side}_joint2"] > narrow[f"{side}_joint2"]


def test_push_in_plus_q_moves_the_arm_in_plus_q():
    """The whole chain: a person pushing joint 4 in +q -> τ̂_ext > 0 -> the arm moves in +q."""
    robot = load_robot("ever6")
    quiet = PlantConfig(sensors=SensorModel(current_noise=0.0, current_resolution=0.0, encoder_counts=0))
    plant = SimulatedRobot(robot, config=quiet)
    tr = plant.truth
    truth = RigidBodyModel(robot.joints, tr.model.copy(), tr.viscous, tr.coulomb, tr.offset, quiet.coulomb_eps)
    j = robot.joints.index("r_joint4")
    joint = AdmittanceJoint("r_joint4", mass=0.05, b_slow=2.0, b_fast=0.5, theta0_deg=50.0)
    adm = VariableAdmittance((joint,), 0.01)
    q_hold = np.radians([0, 10, 50, 0, 10, 50.0])
    plant.reset(q_hold)
    push_at = 0.5

    def person(t, q, dq):
        tau = np.zeros(6)
        tau[j] = 1.0 if t >= push_at else 0.0
        return tau

    obs = MomentumObserver(truth, ObserverGains(np.full(6, 50.0)), 0.01)
    log = run_interaction(plant, obs, adm, (j,), q_hold, person, 2.0)
    assert log.tau_ext_est[-1, j] > 0.9  # estimated along +q
    assert log.q[-1, j] > q_hold[j] + math.radians(5)  # and the arm went along
    # no extra sample of delay: the first tick that sees the push also changes the command
    seen = int(np.argmax(np.abs(log.tau_ext_est[:, j]) > 1e-3))
    moved = int(np.argmax(np.abs(log.q_cmd[:, j] - q_hold[j]) > 1e-12))
    assert seen == moved and log.t[seen] >= push_at


def test_replay_residual_identified_vs_true_vs_nominal(identified):
    robot = load_robot("ever6")
    plant = SimulatedRobot(robot)
    with_params = run_replay(robot, identified / "free.mcap", identified / "params.json", None)
    nominal = run_replay(robot, identified / "free.mcap", None, None, nominal=True)
    # the true model, for the floor: write a params-like model through the runtime's dynamics
    from sysid.validation.replay import replay_dataset

    tr = plant.truth
    truth = RigidBodyModel(robot.joints, tr.model.copy(), tr.viscous, tr.coulomb, tr.offset, plant.config.coulomb_eps,
                           "truth")
    _, true_metrics = replay_dataset(read_dataset(identified / "free.mcap"), truth, 50.0)
    ident, true, nom = with_params["residual_rms"], true_metrics["residual_rms"], nominal["residual_rms"]
    print(f"free-motion residual RMS: identified {ident:.4f}, true {true:.4f}, nominal {nom:.4f} N·m")
    assert ident <= 1.5 * true
    assert nom > 2.0 * ident


def test_replay_tracks_a_known_push(identified, tmp_path):
    robot = load_robot("ever6")
    out = tmp_path / "replay.mcap"
    metrics = run_replay(robot, identified / "pushed.mcap", identified / "params.json", out, gain=50.0)
    print(f"tracking RMSE {metrics['tracking_rmse']:.4f} N·m, delay {metrics['delay_s'] * 1000:.0f} ms")
    assert metrics["tracking_rmse"] < 0.2 and 0.0 <= metrics["delay_s"] <= 0.05  # 1/L = 20 ms
    ds = read_dataset(out)
    assert ds.tau_ext_est is not None and ds.tau_ext_est.shape == ds.q.shape
