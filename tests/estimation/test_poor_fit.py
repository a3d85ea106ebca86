"""The poor-fit warning judges the residual against the noise floor estimate (sysid/estimation/poor_fit.py)."""

from __future__ import annotations

import numpy as np
import pytest

from sysid.dataset import write_dataset
from sysid.estimation import FitSettings, identify
from sysid.estimation.poor_fit import poor_fit_warnings
from sysid.model import robot_from_urdf
from sysid.regressor import FrictionModel, Regressor

from tests.helpers import consistent_truth, random_chain_urdf, synthetic_dataset

NOISE = 0.2  # N·m, white: the floor the estimate must find


@pytest.fixture(scope="module")
def chain(tmp_path_factory):
    folder = tmp_path_factory.mktemp("poorfit")
    (folder / "chain.urdf").write_text(random_chain_urdf(2, seed=7))
    motors = {"defaults": {"gear_ratio": 50, "torque_constant": 0.1, "rotor_inertia": 2e-5, "current_limit": 50.0}}
    robot = robot_from_urdf(folder / "chain.urdf", motors)
    return robot, folder


def _fit(robot, folder, name, terms, coulomb=1.0, cutoff=20.0):
    """Fit ``terms`` on 20 s of a truth with viscous 0.5 N·m·s/rad and ``coulomb`` N·m of Coulomb friction."""
    reg = Regressor(robot, FrictionModel.uniform(robot.joints, ("fv", "fc")))
    truth = consistent_truth(reg, seed=3)
    for joint in robot.joints:
        truth[reg.names.index(f"{joint}.fv")], truth[reg.names.index(f"{joint}.fc")] = 0.5, coulomb
    ds = synthetic_dataset(robot, truth, seconds=20.0, seed=4, friction=reg.friction, noise=NOISE)
    write_dataset(ds, folder / f"{name}.mcap")
    result, _ = identify(robot, [folder / f"{name}.mcap"], [], FitSettings(friction=terms, cutoff_hz=cutoff, prior=0.0))
    return result


def test_the_noise_floor_estimate_finds_white_noise_and_a_noise_level_residual_is_no_poor_fit(chain):
    robot, folder = chain
    result = _fit(robot, folder, "exact", ("fv", "fc"))
    # 20 s at 100 Hz: ~1300 samples per joint after the filter's trim, 64 % of the noise out of
    # band; the variance of that part is known to sqrt(2/830) = 5 %, its root to 2.5 %: 10 % is 4σ
    np.testing.assert_allclose(result.noise_floor, NOISE, rtol=0.10)
    assert not [w for w in result.warnings if w.startswith("poor-fit")], result.warnings


def test_a_model_missing_its_friction_is_a_poor_fit_against_the_floor(chain):
    robot, folder = chain
    result = _fit(robot, folder, "coulomb", ("fv",), coulomb=3.0)  # the truth's Coulomb friction is not modelled
    poor = [w for w in result.warnings if w.startswith("poor-fit")]
    assert poor and all("noise floor estimate" in w for w in poor), result.warnings


def test_the_rule_on_numbers():
    floor = np.array([0.1, 0.1, 0.1])
    # joint a: residual at the floor with almost no torque spread (the wrist that barely moves): fine;
    # joint b: model error 3x the floor, spread only 2x the error: poor; joint c: error 0.3 of the floor: fine
    rmse = np.array([0.101, np.hypot(0.1, 0.3), np.hypot(0.1, 0.03)])
    spread = np.array([0.12, np.hypot(0.1, 0.6), 0.15])
    lines = poor_fit_warnings(("a", "b", "c"), rmse, spread, floor)
    assert len(lines) == 1 and "joint b's" in lines[0] and "noise floor estimate 0.1 N·m" in lines[0]
    # without a floor (unfiltered torque) the spread is the reference, as it says
    assert poor_fit_warnings(("a",), np.array([0.101]), np.array([0.12]), None)[0].count("not filtered") == 1
