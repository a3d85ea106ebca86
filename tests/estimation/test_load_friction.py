"""Load-dependent Coulomb friction (``fl``) identified from a simulated log that has it.

The simulated robot (:class:`SimulatedRobot`: ABA forward dynamics, the friction table's force
law) carries ``fl·s(q̇)·|g_nominal(q)|`` on every joint; the log goes through the whole fit
(preprocessing, cut-off and prior chosen by cross-validation, LMI consistency) like any other.
"""

from __future__ import annotations

import numpy as np
import pytest

from sysid.acquisition import SimulatedRobot
from sysid.acquisition.simulate import SimBlock, SimSettings, check_trajectory, iter_simulation
from sysid.acquisition.trajectory import sine_trajectory
from sysid.acquisition.truth import TrueRobot, draw_true_robot
from sysid.dataset import Dataset, write_dataset
from sysid.errors import InputError
from sysid.estimation import FitSettings, identified_model, identify
from sysid.export.mjcf_export import identified_mjcf
from sysid.export.urdf_export import identified_urdf
from sysid.pipeline.fit_job import parse_friction_option
from sysid.regressor import Regressor
from sysid.regressor.friction import FrictionModel
from sysid.runtime.dynamics import identified_dynamics

#: True load-dependent Coulomb coefficient [N·m per N·m of nominal gravity torque]: 0.1 adds up
#: to 0.7 N·m on ever6's shoulders (|g| <= 7 N·m), next to their 1 N·m Coulomb level.
TRUE_FL = 0.1


def _truth(robot) -> TrueRobot:
    """The default simulated truth (perturbed inertias, viscous + Coulomb) plus fl on every joint."""
    base = draw_true_robot(robot, 5)
    reg = Regressor(robot, FrictionModel.uniform(robot.joints, ("fv", "fc", "fl")))
    phi = reg.nominal()
    for name, value in zip(Regressor(robot).names, base.parameters):
        phi[reg.names.index(name)] = value
    for joint in robot.joints:
        phi[reg.names.index(f"{joint}.fl")] = TRUE_FL
    return TrueRobot(robot, phi, reg.names, offset=base.offset, armature=base.armature, friction=reg.friction)


def _record(robot, truth: TrueRobot, trajectory, seed: int, path) -> None:
    """A 100 Hz log of the trajectory on the simulated robot (default sensor noise), written to path."""
    settings = SimSettings(seed=seed)
    plant = SimulatedRobot(robot, truth, settings.plant, seed=seed)
    blocks = list(iter_simulation(plant, check_trajectory(trajectory, robot, settings), settings))
    cat = {c: np.concatenate([getattr(b, c) for b in blocks]) for c in ("t", *SimBlock.DATASET_CHANNELS)}
    write_dataset(Dataset(cat.pop("t"), names=robot.joints, metadata={"robot": robot.name}, **cat), path)


@pytest.fixture(scope="module")
def fits(ever6, tmp_path_factory):
    """The log fitted with and without the load term: {words: (result, model)}, and the logs' folder."""
    folder = tmp_path_factory.mktemp("load_friction")
    truth = _truth(ever6)
    _record(ever6, truth, sine_trajectory(ever6, 20.0, amplitude=0.6, base_frequency=0.2), 1, folder / "train.mcap")
    _record(ever6, truth, sine_trajectory(ever6, 10.0, amplitude=0.5, base_frequency=0.27), 2, folder / "val.mcap")
    out = {}
    for words in ("viscous,coulomb,load", "viscous,coulomb"):
        terms = parse_friction_option(words, ever6.joints)  # what `sysid fit --friction WORDS` fits
        result, extra = identify(ever6, [folder / "train.mcap"], [folder / "val.mcap"], FitSettings(friction=terms))
        out[words] = result, identified_model(result, extra)
    return out, folder


def test_the_coefficient_is_recovered_within_its_std(fits, ever6):
    _, model = fits[0]["viscous,coulomb,load"]
    assert parse_friction_option("viscous,coulomb,load", ever6.joints) == ("fv", "fc", "fl")
    names = [f"{j}.fl" for j in ever6.joints]
    k = [model.standard.names.index(n) for n in names]
    value, std = model.standard.values[k], model.standard.std[k]
    z = (value - TRUE_FL) / std
    print("fl:", dict(zip(names, np.round(value, 4))), "std", np.round(std, 4), "z", np.round(z, 2))
    # every fl is a base parameter of its own (its own std): the nominal gravity varies along the motion
    assert np.all(np.isfinite(std)) and np.all(std < 0.1 * TRUE_FL)
    # the reported std are right if the errors look like draws of N(0, std²): each within 3 std
    # (seeded data, measured max |z| 0.75) and their RMS near 1, not far above (bias) -- 2 allows
    # the coloured model error at 100 Hz that makes the std somewhat optimistic (README, chi-square)
    assert np.all(np.abs(z) < 3.0) and float(np.sqrt(np.mean(z**2))) < 2.0


def test_without_the_term_validation_is_clearly_worse(fits):
    with_load = fits[0]["viscous,coulomb,load"][0].validation[0][1].rmse_total
    without = fits[0]["viscous,coulomb"][0].validation[0][1].rmse_total
    print(f"validation RMSE with fl {with_load:.4f} N·m, without {without:.4f} N·m")
    # measured 0.101 against 0.120 N·m (default current noise: floor ~0.085 N·m): the missing
    # 0.1·|g| Coulomb level is model error the default set cannot absorb
    assert without > 1.1 * with_load


def test_runtime_and_export_of_the_identified_load_term(fits, ever6):
    _, model = fits[0]["viscous,coulomb,load"]
    dynamics = identified_dynamics(ever6, model)
    fl = np.array([model.friction[j]["fl"] for j in ever6.joints])
    rng = np.random.default_rng(0)
    q, dq = rng.uniform(-1.5, 1.5, (2, 20, ever6.dof))
    gravity = Regressor(ever6, model.friction_model()).nominal_gravity(q)  # the nominal model's, not the identified
    others = dynamics.friction(dq, q) - (model.friction_model().law({j: {t: v for t, v in model.friction[j].items()
                                                                         if t != "fl"} for j in ever6.joints})
                                         .torque(dq))
    # the same products summed in another order: rounding, 1e-12 N·m
    np.testing.assert_allclose(others, fl * np.tanh(dq / model.coulomb_eps) * np.abs(gravity), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(model.friction_torque(dq, q), dynamics.friction(dq, q))
    with pytest.raises(InputError, match="positions"):
        dynamics.friction(dq)
    # no URDF/MJCF element: the exports drop it and say why, with the values
    urdf, mjcf = identified_urdf(ever6, model)[0], identified_mjcf(ever6, model)[1]["not_expressible"]
    for text in (urdf, "\n".join(mjcf)):
        assert "load-dependent Coulomb fl" in text and "dropped" in text and f"{fl[0]:.6g}" in text


@pytest.mark.slow  # one more fit with five candidate sets cross-validated: ~15 s of CPU
def test_auto_picks_the_load_term_where_the_robot_has_it(fits, ever6):
    folder = fits[1]
    result, extra = identify(ever6, [folder / "train.mcap"], [folder / "val.mcap"], FitSettings(friction=("auto",)))
    block = extra["selection"]["friction"]
    assert set(block["chosen"].values()) == {"viscous,coulomb,load"}, block["chosen"]
    # measured: cross-validated 0.096 N·m against 0.128 for the default set; held-out as the fit with the term
    assert block["total_rmse_Nm"]["viscous,coulomb"] > 1.2 * block["total_rmse_Nm"]["viscous,coulomb,load"]
    fixed = fits[0]["viscous,coulomb,load"][0].validation[0][1].rmse_total
    # the same model as the explicit fit; the prior and cut-off are cross-validated with it in
    # the selection, so they may differ a little (measured 0.1017 against 0.1011 N·m)
    assert result.validation[0][1].rmse_total == pytest.approx(fixed, rel=0.02)
