"""The momentum observer, eq. 11-16 (sysid.runtime.observer)."""

from __future__ import annotations

import numpy as np
import pytest

from sysid.acquisition import SimulatedRobot
from sysid.errors import InputError
from sysid.model import load_robot
from sysid.runtime.dynamics import RigidBodyModel
from sysid.runtime.observer import MomentumObserver, ObserverGains, replay_observer


@pytest.fixture(scope="module")
def plant_and_truth():
    robot = load_robot("ever6")
    plant = SimulatedRobot(robot, seed=3)
    tr = plant.truth
    truth = RigidBodyModel(robot.joints, tr.model.copy(), tr.viscous, tr.coulomb, tr.offset,
                           plant.config.coulomb_eps, "truth")
    return robot, plant, truth


def _step_log(plant, joint: int, amplitude: float, t0: float, duration: float, every: int):
    """Hold a pose and apply a step of external torque; log every `every` driver ticks."""
    q0 = np.radians([10, 30, 40, 10, 30, 40])
    plant.reset(q0)
    rows = []
    for k in range(int(round(duration / plant.dt))):
        tau = np.zeros(plant.n)
        if plant.time >= t0 - 1e-12:
            tau[joint] = amplitude
        m = plant.step(q0, None, None, tau)
        if k % every == 0:
            rows.append((m.t, m.q, m.dq, m.current * plant.torque_per_amp))
    t = np.array([r[0] for r in rows])
    return t, np.array([r[1] for r in rows]), np.array([r[2] for r in rows]), np.array([r[3] for r in rows])


@pytest.mark.parametrize("period,gain,drive", [(0.01, 5.0, "trapezoid"), (0.001, 50.0, "hold")])
def test_step_response_is_first_order_with_gain_L(plant_and_truth, period, gain, drive):
    """With the true model a step of τ_ext is seen as A(1 − e^{−L t}): time constant 1/L within 5 %,
    steady state within 2 %. At 1 ms the log is at the drivers' rate, so each torque sample is
    held until the next ("hold")."""
    import scipy.optimize

    _, plant, truth = plant_and_truth
    joint, amplitude, t0 = 3, 2.0, 1.0
    t, q, dq, tau_m = _step_log(plant, joint, amplitude, t0, t0 + 12.0 / gain, int(round(period / plant.dt)))
    r = replay_observer(truth, ObserverGains(np.full(6, gain)), t, q, dq, tau_m, drive)[:, joint]
    tail = t > t0 + 8.0 / gain
    steady = float(np.mean(r[tail]))
    print(f"period {period * 1000:.0f} ms, L={gain}: steady state {steady:.4f} N·m for a {amplitude} N·m step")
    assert abs(steady - amplitude) < 0.02 * amplitude
    # least-squares fit of A(1 − exp(−(t − t0)/T)) over the whole response: the encoder-velocity
    # noise (the 1 ms backward difference of a quantised angle) averages out over ~600 samples
    after = t >= t0
    model = lambda tt, a, tc: a * (1.0 - np.exp(-(tt - t0) / tc))  # noqa: E731
    (a_fit, tc_fit), _ = scipy.optimize.curve_fit(model, t[after], r[after], p0=(amplitude, 1.0 / gain))
    print(f"  time constant {tc_fit * 1000:.2f} ms, 1/L = {1000 / gain:.2f} ms")
    assert abs(tc_fit * gain - 1.0) < 0.05


def test_online_step_equals_batch_replay(plant_and_truth):
    _, plant, truth = plant_and_truth
    t, q, dq, tau_m = _step_log(plant, 1, 1.5, 0.3, 1.0, 10)
    gains = ObserverGains(np.full(6, 20.0))
    batch = replay_observer(truth, gains, t, q, dq, tau_m)
    observer = MomentumObserver(truth, gains, 0.01)
    online = np.array([observer.step(q[k], dq[k], tau_m[k]) for k in range(len(t))])
    np.testing.assert_allclose(online, batch, rtol=0, atol=1e-12)  # same arithmetic, summation order aside
    assert np.all(batch[0] == 0)  # starts at zero: no start-up spike


def test_exact_discretisation_is_stable_where_euler_is_not(plant_and_truth):
    """L·Δt = 5: forward Euler's factor (1 − LΔt) = −4 diverges; exp(−LΔt) does not."""
    _, plant, truth = plant_and_truth
    t, q, dq, tau_m = _step_log(plant, 0, 1.0, 0.2, 1.0, 10)
    r = replay_observer(truth, ObserverGains(np.full(6, 500.0)), t, q, dq, tau_m)
    assert np.all(np.isfinite(r)) and np.max(np.abs(r)) < 3.0  # bounded: no growth at all
    # a ≈ exp(−5) ≈ 0: the estimate is the raw per-sample residual, noisy but centred on the step
    assert abs(np.mean(r[-30:, 0]) - 1.0) < 0.05
    assert abs(1 - 500.0 * 0.01) > 1  # the Euler recursion r_k = (1 − LΔt) r_{k−1} + ... would blow up


def test_bad_gains_and_shapes(plant_and_truth):
    _, _, truth = plant_and_truth
    with pytest.raises(InputError, match=">= 0.001 1/s"):
        ObserverGains(np.array([10.0, -1.0]))
    # a positive gain too small for the discrete filter (its pole rounds to 1: found by the fuzz test)
    with pytest.raises(InputError, match=">= 0.001 1/s"):
        ObserverGains(np.array([10.0, 6e-291]))
    with pytest.raises(InputError, match="one per joint"):
        MomentumObserver(truth, ObserverGains(np.array([1.0, 2.0])), 0.01)
    with pytest.raises(InputError, match="uniformly"):
        replay_observer(truth, ObserverGains(np.ones(6)), np.array([0, 0.01, 0.03]), np.zeros((3, 6)),
                        np.zeros((3, 6)), np.zeros((3, 6)))
