"""params.json carries the drives the fit used (sysid/regressor/identified_drives.py): a self-contained model."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from sysid.dataset import write_dataset
from sysid.errors import MotorSpecError
from sysid.estimation import FitSettings, identified_model, identify
from sysid.jsonable import to_jsonable
from sysid.model import robot_from_urdf
from sysid.regressor import FrictionModel, Regressor
from sysid.regressor.identified import IdentifiedModel

from tests.helpers import consistent_truth, random_chain_urdf, synthetic_dataset

#: Distinct values per joint, so a swapped joint or field would show.
MOTORS = {"joints": {
    "j1": {"gear_ratio": 80, "torque_constant": 0.11, "rotor_inertia": 3e-5, "current_limit": 6.0,
           "friction": {"viscous": 0.4, "coulomb": 0.9}, "limits": {"velocity": 2.5, "acceleration": 30.0}},
    "j2": {"gear_ratio": 50, "torque_constant": 0.07, "rotor_inertia": 1e-5,
           "friction": {"viscous": 0.2, "coulomb": 0.3, "offset": 0.05}, "limits": {"lower_deg": -90, "upper_deg": 90}},
}}


@pytest.fixture(scope="module")
def fitted(tmp_path_factory):
    """A 2-joint chain fitted with MOTORS on 6 s of synthetic torque; its saved params and the URDF path."""
    folder = tmp_path_factory.mktemp("drives")
    (folder / "chain.urdf").write_text(random_chain_urdf(2, seed=11))
    robot = robot_from_urdf(folder / "chain.urdf", MOTORS)
    reg = Regressor(robot, FrictionModel.uniform(robot.joints, ("fv", "fc")))
    write_dataset(synthetic_dataset(robot, consistent_truth(reg, seed=2), seconds=6.0, seed=3, friction=reg.friction),
                  folder / "run.mcap")
    result, extra = identify(robot, [folder / "run.mcap"], [], FitSettings(cutoff_hz=20.0, prior=0.0))
    path = identified_model(result, extra).save(folder / "params.json")
    return robot, path, folder


def _same_drives(a, b) -> None:
    for joint in a.joints:
        da, db = a.drives[joint], b.drives[joint]
        assert da.motor == db.motor and da.friction == db.friction, joint
        assert da.limits == db.limits, joint


def test_the_rebuilt_robot_has_the_fits_motors_friction_and_limits(fitted):
    robot, path, _ = fitted
    rebuilt = IdentifiedModel.load(path).rebuild_robot()
    _same_drives(robot, rebuilt)
    np.testing.assert_array_equal(rebuilt.model.armature, robot.model.armature)  # N²·J: the known armature
    np.testing.assert_array_equal(rebuilt.torque_per_amp(), robot.torque_per_amp())
    assert math.isinf(rebuilt.drives["j2"].motor.current_limit)  # unlimited stays unlimited


def test_an_older_file_without_drives_rebuilds_the_same_motors(fitted):
    """sysid.params/1: the motors block, limits and the nominal friction of the fitted terms give the
    same drives (a nominal term the fit did not have, j2's offset, such a file never held)."""
    robot, path, _ = fitted
    content = to_jsonable(IdentifiedModel.load(path).to_dict())
    content["schema"] = "sysid.params/1"
    content.pop("drives")
    old = IdentifiedModel.from_dict(content)
    assert old.drives is None
    rebuilt = old.rebuild_robot()
    for joint in robot.joints:
        given, back = robot.drives[joint], rebuilt.drives[joint]
        assert back.motor == given.motor and back.limits == given.limits, joint
        assert (back.friction.viscous, back.friction.coulomb) == (given.friction.viscous, given.friction.coulomb)
    assert rebuilt.drives["j2"].friction.offset == 0.0


def test_a_command_robot_without_motors_takes_the_fits(fitted):
    robot, path, folder = fitted
    bare = robot_from_urdf(folder / "chain.urdf")  # what `sysid replay chain.urdf --params` loads
    assert bare.motors == (None, None)
    given = IdentifiedModel.load(path).robot_with_drives(bare, motors_given=False)
    _same_drives(robot, given)
    assert given.joints == bare.joints and given.urdf == bare.urdf


def test_a_motors_file_given_again_is_checked_field_by_field(fitted, tmp_path):
    robot, path, folder = fitted
    model = IdentifiedModel.load(path)
    assert model.robot_with_drives(robot, motors_given=True) is robot  # the same file: kept as given
    for joint, key, value, named in (("j2", "torque_constant", 0.08, "joint j2 torque_constant"),
                                     ("j1", "friction", {"viscous": 0.5, "coulomb": 0.9}, "joint j1 friction.viscous"),
                                     ("j1", "limits", {"velocity": 3.0, "acceleration": 30.0},
                                      "joint j1 limits.velocity")):
        other = {"joints": {j: dict(e) for j, e in MOTORS["joints"].items()}}
        other["joints"][joint][key] = value
        with pytest.raises(MotorSpecError) as info:
            model.robot_with_drives(robot_from_urdf(folder / "chain.urdf", other), True, "params.json")
        message = str(info.value)
        assert named in message and "params.json" in message and "\n" not in message, message
    with pytest.raises(MotorSpecError, match="the fit had a motor, --motors gives none"):
        model.robot_with_drives(robot_from_urdf(folder / "chain.urdf"), True)


def test_a_fit_without_motors_records_so(fitted):
    _, _, folder = fitted
    bare = robot_from_urdf(folder / "chain.urdf")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result, extra = identify(bare, [folder / "run.mcap"], [], FitSettings(cutoff_hz=20.0, prior=0.0))
    model = identified_model(result, extra)
    assert model.missing_motors() == ("j1", "j2")
    assert IdentifiedModel.from_dict(model.to_dict()).rebuild_robot().motors == (None, None)
