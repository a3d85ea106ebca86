"""New friction terms recovered from simulated data, and ``--friction auto`` choosing them.

The data come from the simulated robot (:class:`SimulatedRobot`, ABA forward dynamics with the
table's friction force) carrying a known Stribeck or asymmetric Coulomb friction.
"""

from __future__ import annotations

import numpy as np
import pytest

from sysid.acquisition import PlantConfig, SensorModel, SimulatedRobot
from sysid.acquisition.truth import TrueRobot
from sysid.estimation.bounds import physical_bounds
from sysid.estimation.fit import FitOptions
from sysid.estimation.friction_select import choose_friction, set_label, wide_model
from sysid.pipeline.fit_job import parse_friction_option
from sysid.errors import InputError
from sysid.regressor import Regressor
from sysid.regressor.friction import FrictionModel
from sysid.regressor.normal_equations import normal_equations_of

_PERFECT = SensorModel(current_noise=0.0, current_resolution=0.0, encoder_counts=16384)
TRUE = {"fv": 0.4, "fc": 0.8, "fs": 1.2, "fcp": 1.5, "fcn": 0.3}  # N·m·s/rad, N·m


_RUNS: dict = {}


def _run(robot, terms: tuple[str, ...], seconds: float = 8.0):
    """:func:`_simulate`, once per term set (the Stribeck run serves two tests)."""
    if terms not in _RUNS:
        _RUNS[terms] = _simulate(robot, terms, seconds)
    return _RUNS[terms]


def _simulate(robot, terms: tuple[str, ...], seconds: float):
    """True states and motor torque of a slow multi-sine motion, friction ``terms`` at TRUE values."""
    fm = FrictionModel.uniform(robot.joints, terms)
    reg = Regressor(robot, fm)
    phi = reg.nominal()
    for j in robot.joints:
        for t in terms:
            phi[reg.names.index(f"{j}.{t}")] = TRUE[t]
    truth = TrueRobot(robot, phi, reg.names, offset=np.zeros(robot.dof), armature=np.array(robot.model.armature),
                      friction=fm)
    plant = SimulatedRobot(robot, truth, PlantConfig(sensors=_PERFECT))
    lim = robot.limit_arrays()
    q0 = 0.5 * (lim["lower"] + lim["upper"])
    freq = 0.15 + 0.05 * np.arange(robot.dof)
    plant.reset(q0)
    rows = []
    for k in range(int(seconds / plant.dt)):
        t = k * plant.dt
        ref = q0 + 0.25 * np.sin(2 * np.pi * freq * t) * np.sin(np.pi * min(t, 1.0) / 2) ** 2
        plant.step(ref, None, None, None)
        rows.append((plant.last.q, plant.last.dq, plant.last.ddq, plant.last.tau_motor))
    q, dq, ddq, tau = (np.array(x) for x in zip(*rows))
    return truth, reg, q, dq, ddq, tau


@pytest.mark.parametrize("terms", [("fv", "fc", "fs"), ("fv", "fcp", "fcn")], ids=["stribeck", "asymmetric"])
def test_known_friction_is_recovered_from_simulated_data(ever6, terms):
    truth, reg, q, dq, ddq, tau = _run(ever6, terms)
    assert np.mean(np.abs(dq) < 0.1) > 0.05 and np.all(dq.min(0) < -0.1) and np.all(dq.max(0) > 0.1)
    y = reg.matrix(q, dq, ddq)
    target = tau - reg.known_torque(ddq)
    phi, *_ = np.linalg.lstsq(y.reshape(-1, reg.n_params), target.reshape(-1), rcond=None)
    for j in ever6.joints:
        for t in terms:
            # noise-free states and torque: the identifiable friction values come back to 1e-6 (rounding
            # of the integrator's states through a least squares of condition ~1e4)
            assert phi[reg.names.index(f"{j}.{t}")] == pytest.approx(TRUE[t], rel=1e-6), f"{j}.{t}"


def test_auto_picks_stribeck_where_the_robot_has_it(ever6):
    truth, _, q, dq, ddq, tau = _run(ever6, ("fv", "fc", "fs"))
    wide = Regressor(ever6, wide_model(ever6.joints))
    rng = np.random.default_rng(5)
    noisy = tau + rng.normal(0.0, 0.02, tau.shape)  # 0.02 N·m current noise
    folds = []
    for block in np.array_split(np.arange(len(q)), 4):
        y = wide.matrix(q[block], dq[block], ddq[block])
        t = noisy[block] - wide.known_torque(ddq[block])
        folds.append(normal_equations_of(wide.names, ever6.joints, y, t, y, t))
    one_way = [ever6.joints[0]]  # as if it moved one way only: no set with two dry terms for it
    chosen, block = choose_friction(ever6, wide.friction, folds, lambda r: physical_bounds(r.names),
                                    FitOptions(consistency="none", prior=0.0), one_way=one_way)
    assert block["not_offered"] == {one_way[0]: ["viscous,coulomb,offset", "viscous,asymmetric",
                                                 "viscous,coulomb,load"]}
    assert block["scores_rmse_Nm"][one_way[0]]["viscous,asymmetric"] is None
    assert all(v == "viscous,coulomb,stribeck" for v in block["chosen"].values()), block["chosen"]
    assert chosen.terms == tuple(("fv", "fc", "fs") for _ in ever6.joints)
    scores = block["total_rmse_Nm"]
    # the default set cannot express the breakaway: its held-out error is well above the chosen one's
    assert scores["viscous,coulomb"] > 1.5 * scores["viscous,coulomb,stribeck"]
    assert set(block["scores_rmse_Nm"][ever6.joints[1]]) == {"viscous,coulomb", "viscous,coulomb,offset",
                                                             "viscous,asymmetric", "viscous,coulomb,stribeck",
                                                             "viscous,coulomb,load"}


def test_friction_option_parses_auto():
    joints = ("a", "b")
    assert parse_friction_option("auto", joints) == ("auto",)
    assert parse_friction_option("auto,armature", joints) == ("auto", "Ia")
    assert parse_friction_option("viscous,asymmetric", joints) == ("fv", "fcp", "fcn")
    assert set_label(("fv", "fcp", "fcn")) == "viscous,asymmetric"
    with pytest.raises(InputError, match="auto"):
        parse_friction_option("a=auto", joints)
