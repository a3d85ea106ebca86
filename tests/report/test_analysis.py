"""The identification figures' numbers: Fig. 2's RMSE is the fit's, parameter flags, true base parameters."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sysid.dataset import write_dataset
from sysid.estimation import FitSettings, identified_model, identify
from sysid.model import load_robot
from sysid.regressor.identified import StandardParameters
from sysid.regressor import Regressor
from sysid.report import base_rows, compare_torque, fitted_model, parameter_rows, true_parameters

from tests.helpers import consistent_truth, synthetic_dataset


@pytest.fixture(scope="module")
def fit(tmp_path_factory):
    folder = tmp_path_factory.mktemp("analysis")
    robot = load_robot("ever6")
    regressor = Regressor(robot)
    truth = consistent_truth(regressor, seed=5)
    meta = {"truth": {"parameters": {"names": list(regressor.names), "values": truth.tolist()}},
            "torque_noise_floor_Nm": [0.05] * robot.dof}
    for name, seed in (("train", 6), ("val", 7)):
        ds = synthetic_dataset(robot, truth, seconds=30.0, seed=seed)
        write_dataset(ds.with_metadata(**meta), folder / f"{name}.mcap")
    result, extra = identify(robot, [folder / "train.mcap"], [folder / "val.mcap"], FitSettings())
    return folder, robot, truth, identified_model(result, extra).to_dict()


def test_torque_comparison_reproduces_the_fit_rmse(fit):
    from sysid.dataset import read_dataset

    folder, robot, _, params = fit
    model = fitted_model(params)
    assert model.regressor.names == tuple(p["name"] for p in params["parameters"])
    train = compare_torque(model, read_dataset(folder / "train.mcap"), "train.mcap", "train")
    val = compare_torque(model, read_dataset(folder / "val.mcap"), "val.mcap", "validation")
    # same samples, same model; only the summation order differs from the normal equations'
    assert train.rmse_total == pytest.approx(params["fit"]["train"]["rmse_total"], rel=1e-9)
    assert val.rmse_total == pytest.approx(params["fit"]["validation"][0]["rmse_total"], rel=1e-9)
    np.testing.assert_allclose(train.rmse, list(params["fit"]["train"]["rmse_per_joint"].values()), rtol=1e-9)
    assert train.measured.shape == train.estimated.shape == (train.t.size, robot.dof)
    np.testing.assert_array_equal(train.noise_floor, np.full(robot.dof, 0.05))
    # white noise of 0.05 N·m is all that is left (the model class holds the truth)
    assert 0.045 < val.rmse_total < 0.055


def test_true_base_parameters_are_recovered_within_their_uncertainty(fit):
    folder, robot, truth, params = fit
    from sysid.dataset import read_dataset

    names = tuple(p["name"] for p in params["parameters"])
    true = true_parameters(read_dataset(folder / "train.mcap").metadata, names, robot.joints)
    np.testing.assert_array_equal(true, truth)
    rows = base_rows(fitted_model(params).identified.base, true)
    errors = np.array([r.error_sigma for r in rows])
    assert np.all(np.isfinite(errors))
    # errors in units of σ should look standard normal; a biased fit would push the median far out
    assert np.median(np.abs(errors)) < 1.5 and np.mean(np.abs(errors) < 3) > 0.9


def test_parameter_rows_flag_values_at_their_bounds():
    params = StandardParameters(("a", "b", "c", "d"), [0.35, 0.65 - 1e-9, 0.5, 2.0], [0.5, 0.5, 0.5, 1.0],
                                [0.35, 0.35, 0.35, 0.0], [0.65, 0.65, 0.65, math.inf], [math.nan, 0.01, math.nan, 0.1])
    rows = parameter_rows(params, np.array([0.4, 0.6, math.nan, 1.9]))
    assert [r.at_bound for r in rows] == ["lower", "upper", "", ""]
    assert rows[2].position == pytest.approx(0.5) and math.isnan(rows[3].position) and rows[3].upper == math.inf
    assert math.isnan(rows[0].std) and rows[1].std == 0.01 and rows[0].true == 0.4


def test_without_truth_metadata_there_are_no_true_values():
    assert true_parameters({"source": "import"}, ("a",), ("j",)) is None
