"""Gravity compensation from nominal and identified parameters."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest

from sysid.acquisition import draw_true_robot
from sysid.errors import JointMismatchError
from sysid.model import load_robot
from sysid.runtime import GravityCompensation

from tests.runtime.fitted import fit_true_torso


@pytest.fixture(scope="module")
def torso():
    return load_robot("vsa_torso")


@pytest.fixture(scope="module")
def params(tmp_path_factory):
    return fit_true_torso(tmp_path_factory.mktemp("gravity"))


def _poses(robot, count: int, seed: int) -> np.ndarray:
    lim = robot.limit_arrays()
    return np.random.default_rng(seed).uniform(lim["lower"], lim["upper"], (count, robot.dof))


def test_nominal_is_the_model_gravity(torso):
    g = GravityCompensation.nominal(torso)
    q = _poses(torso, 20, 0)
    ref = np.array([pin.computeGeneralizedGravity(torso.model, torso.model.createData(), row) for row in q])
    np.testing.assert_allclose(g(q), ref, atol=1e-12)  # same pinocchio call; nominal offset is 0
    assert g.torque(q[0]).shape == (8,) and g.describe()["source"] == "nominal"


def test_identified_is_closer_to_the_truth_than_nominal(torso, params):
    truth = draw_true_robot(torso)
    q = _poses(torso, 200, 1)
    true_g = np.array([pin.computeGeneralizedGravity(truth.model, truth.model.createData(), row) for row in q])
    rms = {name: np.sqrt(((g(q) - true_g) ** 2).mean(axis=0))
           for name, g in (("nominal", GravityCompensation.nominal(torso)),
                           ("identified", GravityCompensation.identified(params, torso)))}
    print(f"\nRMS gravity error [N·m] nominal {rms['nominal'].round(4)}, identified {rms['identified'].round(4)}")
    # shoulder joints carry the load: the truth's ±20 % masses give the nominal model errors of
    # 0.03-0.07 N·m there; a fit to the noise floor of 0.05 N·m recovers G to a few mN·m
    shoulders = [torso.joints.index(j) for j in ("l_joint1", "l_joint2", "r_joint1", "r_joint2")]
    assert np.all(rms["identified"][shoulders] < 0.25 * rms["nominal"][shoulders])


def test_params_of_another_robot_or_joint_set_are_refused(torso, params, tmp_path):
    content = json.loads(params.read_text())
    content["robot"] = "ever6"
    other = tmp_path / "other.json"
    other.write_text(json.dumps(content))
    with pytest.raises(JointMismatchError, match="fitted on robot 'ever6'"):
        GravityCompensation.identified(other, torso)
    with pytest.raises(JointMismatchError, match="same --joints"):
        GravityCompensation.identified(params, load_robot("vsa_torso", joints=["r_joint1", "r_joint2"]))
