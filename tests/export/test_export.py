"""params.json, YAML and the identified URDF (sysid.export)."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest
import yaml

from sysid.dataset import write_dataset
from sysid.estimation import FitOptions, FitSettings, identify
from sysid.estimation import identified_model
from sysid.export import export_params
from sysid.regressor.identified import IdentifiedModel
from sysid.model import load_robot
from sysid.regressor import FrictionModel, Regressor, coulomb_shape

from tests.helpers import consistent_truth, smooth_motion, synthetic_dataset


@pytest.fixture(scope="module", params=["default", "armature_locked"])
def fitted(request, tmp_path_factory):
    folder = tmp_path_factory.mktemp(request.param)
    if request.param == "default":
        robot = load_robot("ever6")
        terms = ("fv", "fc")
    else:  # joints locked at non-zero angles, armature and offset identified
        robot = load_robot("ever6", joints=["r_joint1", "r_joint2", "r_joint4", "r_joint5"],
                           locked={"r_joint3": -0.8, "r_joint6": 0.4})
        terms = ("fv", "fc", "fo", "Ia")
    reg = Regressor(robot, FrictionModel.uniform(robot.joints, terms))
    truth = consistent_truth(reg, seed=21)
    write_dataset(synthetic_dataset(robot, truth, seconds=30.0, seed=22, friction=reg.friction), folder / "run.mcap")
    result, extra = identify(robot, [folder / "run.mcap"], [], FitSettings(options=FitOptions(consistency="lmi"),
                                                                             friction=terms))
    path = identified_model(result, extra).save(folder / "params.json")
    return robot, result, path, folder


def test_params_file_has_the_design_keys(fitted):
    robot, result, path, _ = fitted
    content = json.loads(path.read_text())
    assert content["schema"] == "sysid.params/2" and content["joints"] == list(robot.joints)
    fit = content["fit"]
    for key in ("condition_number", "train", "validation", "solver", "bounds", "n_samples", "physically_consistent",
                "inputs", "preprocessing"):
        assert key in fit, key
    assert set(fit["train"]) >= {"rmse_total", "rmse_per_joint", "nrmse_per_joint"}
    assert len(fit["inputs"][0]["sha256"]) == 64 and fit["preprocessing"]["trim_samples_each_end"] > 0
    entry = content["parameters"][0]
    assert set(entry) == {"name", "value", "nominal", "lower", "upper", "std"}
    assert len(content["base_parameters"]["names"]) == result.base.rank
    assert fit["physically_consistent"] is True


def test_identified_urdf_reproduces_the_fitted_prediction(fitted):
    robot, result, path, folder = fitted
    urdf = folder / "identified.urdf"
    export_params(path, "urdf", urdf)
    model = pin.buildModelFromUrdf(str(urdf))
    assert [model.names[i] for i in range(1, model.njoints)] == list(robot.joints)  # locked joints became fixed
    params = IdentifiedModel.load(path)
    fr = params.friction_arrays()
    _, q, dq, ddq = smooth_motion(robot, 2.0, 0.05, seed=3)
    data = model.createData()
    rnea = np.array([pin.rnea(model, data, q[k], dq[k], ddq[k]) for k in range(len(q))])
    from_urdf = rnea + fr["fv"] * dq + fr["fc"] * coulomb_shape(dq, fr["eps"][0]) + fr["fo"] + params.armature() * ddq
    predicted = result.predict(q, dq, ddq)
    np.testing.assert_allclose(from_urdf, predicted, rtol=0, atol=1e-9)  # 17-digit floats in the URDF
    # the URDF's <dynamics> carry the exported viscous and Coulomb friction
    text = urdf.read_text()
    assert f'damping="{float(fr["fv"][0])!r}"' in text


def test_yaml_export_equals_json(fitted):
    _, _, path, folder = fitted
    export_params(path, "yaml", folder / "params.yaml")
    assert yaml.safe_load((folder / "params.yaml").read_text()) == json.loads(path.read_text())
    assert IdentifiedModel.load(folder / "params.yaml").names == IdentifiedModel.load(path).names


def test_runtime_model_from_params(fitted):
    robot, result, path, _ = fitted
    params = IdentifiedModel.load(path)
    model = params.pinocchio_model(params.rebuild_robot())
    q = np.full(robot.dof, 0.3)
    dq = np.full(robot.dof, 0.1)
    ddq = np.full(robot.dof, -0.2)
    fr = params.friction_arrays()
    tau = pin.rnea(model, model.createData(), q, dq, ddq) + fr["fv"] * dq + fr["fc"] * coulomb_shape(dq, fr["eps"][0]) + fr["fo"]
    np.testing.assert_allclose(tau, result.predict(q, dq, ddq)[0], atol=1e-9)
