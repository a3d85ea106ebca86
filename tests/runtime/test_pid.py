"""The joint PID of seed 001 §3.2 (Fig. 3.10): saturations, anti-windup, the 8 ms preset, no extra delay."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sysid.acquisition import PlantConfig, SimulatedRobot, draw_true_robot
from sysid.errors import InputError
from sysid.model import load_robot
from sysid.pipeline.reach_run import ReachSpec, run_reach
from sysid.runtime import CONTROL_PERIOD_S, GravityCompensation, JointPID, PIDGains


def _pid(n: int = 2, *, kp=10.0, ki=5.0, kd=0.5, limit=2.0, e_max=math.inf, lower=None, upper=None, ff=None,
         dt=CONTROL_PERIOD_S) -> JointPID:
    gains = PIDGains(kp=np.full(n, kp), ki=np.full(n, ki), kd=np.full(n, kd), error_limit=e_max,
                     derivative_filter_hz=None)
    return JointPID(gains, dt, np.full(n, limit), lower, upper, feedforward=ff)


def _cmd(pid: JointPID, q_ref, q_meas, dq_ref=None, dq_meas=None):
    n = pid.n_joints
    z = np.zeros(n)
    return pid.command(np.asarray(q_ref, float), z if dq_ref is None else dq_ref, z, np.asarray(q_meas, float),
                       z if dq_meas is None else dq_meas)


def test_preset_period_and_tuning():
    assert CONTROL_PERIOD_S == 0.008  # the report's sampling time (§3.1.2)
    j = np.array([0.03, 0.05])
    g = PIDGains.tuned(j, bandwidth_hz=5.0, integral_time_s=2.0)
    om = 2 * math.pi * 5.0
    np.testing.assert_allclose(g.kp, j * om**2)  # critically damped pair at -ω (exact formulas)
    np.testing.assert_allclose(g.kd, 2 * j * om)
    np.testing.assert_allclose(g.ki, g.kp / 2.0)
    with pytest.raises(InputError, match="kd"):
        PIDGains(kp=[1.0, 1.0], ki=[0.0, 0.0], kd=[1.0, -1.0])
    with pytest.raises(InputError, match="error_limit"):
        PIDGains(kp=[1.0], ki=[0.0], kd=[0.0], error_limit=0.0)


def test_output_saturation_reports_the_mask():
    pid = _pid(limit=2.0)
    tau, sat = _cmd(pid, [1.0, 0.01], [0.0, 0.0])  # kp·e = 10 N·m on joint 0, 0.1 on joint 1
    assert tau[0] == 2.0 and sat.tolist() == [True, False]
    assert pid.last.u[0] > 2.0  # the unsaturated sum is kept for inspection


def test_input_and_feedback_saturation():
    pid = _pid(kp=10.0, ki=0.0, kd=0.0, limit=100.0, e_max=0.2, lower=np.array([-1.0, -1.0]),
               upper=np.array([1.0, 1.0]))
    _cmd(pid, [0.5, 3.0], [0.0, 0.9])
    np.testing.assert_allclose(pid.last.e, [0.2, 0.1])  # e clipped to e_max; a reference past +1 rad acts as +1
    _cmd(pid, [1.0, 0.0], [1.5, 0.0])  # a reading past the limit is clipped on the feedback route
    assert pid.last.e[0] == 0.0


def test_anti_windup_holds_the_integral_while_pushing_into_the_limit():
    pid = _pid(kp=10.0, ki=20.0, kd=0.0, limit=1.0)
    for _ in range(200):  # 1.6 s of a large error the motor cannot correct
        tau, sat = _cmd(pid, [1.0, 0.0], [0.0, 0.0])
    assert sat[0] and pid.integral[0] == pytest.approx(0.0)  # saturated from the first tick: no growth
    tau, sat = _cmd(pid, [-0.05, 0.0], [0.0, 0.0])  # the error reverses
    assert not sat[0] and tau[0] < 0.0  # the output leaves the limit at once (no wound-up integral)


def test_integral_torque_is_bounded_by_the_output_limit():
    pid = _pid(kp=0.0, ki=50.0, kd=0.0, limit=1.0)
    for _ in range(500):  # below the limit the integral grows; its torque share stops at ±τ_max
        _cmd(pid, [0.01, -0.01], [0.0, 0.0])
    np.testing.assert_allclose(pid.last.i, [1.0, -1.0])


def test_reset_preloads_the_integral_minus_the_feedforward():
    ff = lambda q: np.array([0.3, -0.2])  # noqa: E731 - a constant feed-forward [N·m]
    pid = _pid(ki=5.0, limit=5.0, ff=ff)
    pid.reset(np.array([1.0, 1.0]), q_ref=np.zeros(2))
    tau, _ = _cmd(pid, [0.0, 0.0], [0.0, 0.0])
    # at zero error the output is the holding torque: integral 0.7 / 1.2 plus feed-forward; one
    # tick of zero error adds nothing to the integral
    np.testing.assert_allclose(tau, [1.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(pid.last.i, [0.7, 1.2], atol=1e-12)


@pytest.fixture(scope="module")
def torso():
    return load_robot("vsa_torso")


def test_command_of_tick_k_acts_at_tick_k(torso):
    """The report lost one 8 ms sample between blocks; here the loop reads, computes and acts in one tick."""
    robot = torso
    n = robot.dof
    gains = PIDGains.tuned(np.full(n, 0.03), 5.0, 2.0)
    pid = JointPID(gains, CONTROL_PERIOD_S, np.full(n, 6.0), feedforward=GravityCompensation.nominal(robot))
    plant = SimulatedRobot(robot, draw_true_robot(robot), PlantConfig(driver_rate=1 / CONTROL_PERIOD_S),
                           controller=pid)
    q0 = np.radians([90.0, 0, 0, -30.0, -90.0, 0, 0, -30.0])
    plant.reset(q0, hold=False)
    step_tick, step = 20, np.radians(2.0)
    j = robot.joints.index("r_joint4")
    taus, vel_after = [], []
    for k in range(30):
        q_ref = q0.copy()
        if k >= step_tick:
            q_ref[j] += step
        meas = plant.step(q_ref)
        # the PID's error at tick k uses the encoder reading of tick k (the measurement returned)
        np.testing.assert_allclose(pid.last.e, q_ref - meas.q, atol=1e-15)
        # and the torque applied over tick k is the one the PID computed at tick k
        np.testing.assert_array_equal(plant.last.tau_motor, pid.last.tau)
        taus.append(plant.last.tau_motor[j])
        vel_after.append(plant.state[1][j])
    jump = taus[step_tick] - taus[step_tick - 1]
    # the step acts in its own tick: kp·Δ (the other terms change by far less in one tick)
    assert jump == pytest.approx(gains.kp[j] * step, rel=0.05)
    assert abs(vel_after[step_tick - 1]) < 1e-3 < vel_after[step_tick]  # the joint moves during that tick


def test_reach_runs_at_the_8_ms_preset_and_gravity_feedforward_helps(torso, capsys):
    """Same gains; the nominal feed-forward alone already shortens the reach (full loop: tests/integration)."""
    spec = ReachSpec(arm="right", target=(0.2, 0.1, -0.05), hold_s=2.0)
    assert spec.dt == 0.008
    none = run_reach(torso, spec)
    nominal = run_reach(torso, spec, GravityCompensation.nominal(torso))
    np.testing.assert_array_equal(none.gains.kp, nominal.gains.kp)  # the same PID
    assert np.diff(none.t).max() == pytest.approx(0.008) and not none.saturated
    with capsys.disabled():
        print(f"\nreach right (0.2, 0.1, -0.05), 2 s + 2 s: none {1e3 * none.final_error_m:.3f} mm / "
              f"{none.settling_time_s} s; nominal {1e3 * nominal.final_error_m:.3f} mm / {nominal.settling_time_s} s")
    assert nominal.final_error_m < none.final_error_m
    assert nominal.settling_time_s is not None
    assert none.settling_time_s is None or nominal.settling_time_s < none.settling_time_s
