"""The identified model (sysid.regressor.identified): built once by the fit, one params.json, read back the same."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sysid.dataset import write_dataset
from sysid.errors import InputError, JointMismatchError
from sysid.estimation import FitSettings, identified_model, identify
from sysid.jsonable import to_jsonable
from sysid.model import robot_from_urdf
from sysid.regressor.identified import IdentifiedModel
from sysid.regressor import FrictionModel, Regressor

from tests.helpers import consistent_truth, random_chain_urdf, synthetic_dataset

TERMS = ("fv", "fc", "fo", "Ia")


@pytest.fixture(scope="module")
def fitted(tmp_path_factory):
    """A 3-joint chain fitted with every friction term on 6 s of synthetic torque; its model and result."""
    folder = tmp_path_factory.mktemp("identified")
    (folder / "chain.urdf").write_text(random_chain_urdf(3, seed=3))
    motors = {"defaults": {"gear_ratio": 50, "torque_constant": 0.1, "rotor_inertia": 2e-5, "current_limit": 5.0}}
    robot = robot_from_urdf(folder / "chain.urdf", motors)
    reg = Regressor(robot, FrictionModel.uniform(robot.joints, TERMS))
    truth = consistent_truth(reg, seed=4)
    write_dataset(synthetic_dataset(robot, truth, seconds=6.0, seed=5, friction=reg.friction), folder / "run.mcap")
    result, extra = identify(robot, [folder / "run.mcap"], [], FitSettings(friction=TERMS))
    return identified_model(result, extra), result, folder


def test_the_file_round_trips_exactly(fitted, tmp_path):
    model, _, _ = fitted
    content = to_jsonable(model.to_dict())
    for suffix in (".json", ".yaml"):
        path = model.save(tmp_path / f"params{suffix}")
        loaded = IdentifiedModel.load(path)
        assert to_jsonable(loaded.to_dict()) == content
        assert loaded.robot is None and model.robot is not None  # the file holds no RobotSpec
    # the keys in the order params.json has always had
    assert list(content)[:4] == ["schema", "created", "robot", "robot_source"]
    assert list(content)[-4:] == ["base_parameters", "friction", "motors", "fit"]
    assert json.loads((tmp_path / "params.json").read_text()) == content


def test_what_the_fit_identified_is_what_the_model_holds(fitted):
    model, result, _ = fitted
    np.testing.assert_array_equal(model.values, result.phi)
    np.testing.assert_array_equal(model.base.values, result.beta)
    np.testing.assert_array_equal(model.base.cov, result.beta_cov)
    np.testing.assert_array_equal(model.base.E, result.base.E)
    assert model.names == result.regressor.names
    for joint in model.joints:
        for term in TERMS:
            assert model.friction[joint][term] == model.value(f"{joint}.{term}")
    np.testing.assert_array_equal(model.armature_known(), result.regressor.armature_known())


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_pinocchio_model_and_friction_give_the_regressor_torque(fitted, seed):
    """RNEA of the identified pinocchio model (armature in) plus τ_f(q̇) is Y(q, q̇, q̈)·φ (eq. 1-2)."""
    model, result, _ = fitted
    pm = model.pinocchio_model()
    data = pm.createData()
    rng = np.random.default_rng(seed)
    q, dq, ddq = rng.uniform(-2, 2, (3, 3))
    expected = result.predict(q[None], dq[None], ddq[None])[0]
    got = pin.rnea(pm, data, q, dq, ddq) + model.friction_torque(dq)
    # two evaluations of the same model (recursion against regressor columns): round-off only
    np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-9)


def test_the_loaded_model_is_the_same_dynamics(fitted, tmp_path):
    model, _, _ = fitted
    loaded = IdentifiedModel.load(model.save(tmp_path / "params.json"))
    a, b = model.pinocchio_model(), loaded.pinocchio_model()  # in memory: the fit's robot; loaded: rebuilt
    for k in range(1, a.njoints):
        np.testing.assert_array_equal(a.inertias[k].toDynamicParameters(), b.inertias[k].toDynamicParameters())
    np.testing.assert_array_equal(a.armature, b.armature)
    dq = np.linspace(-1, 1, 9).reshape(3, 3)
    np.testing.assert_array_equal(model.friction_torque(dq), loaded.friction_torque(dq))
    assert loaded.friction_model() == model.friction_model()


def test_variants_leave_the_original_alone(fitted):
    model, _, _ = fitted
    with_load = model.with_payload({"link": model.links[-1], "mass": 0.5})
    assert model.payload is None and with_load.payload["mass"] == 0.5
    assert list(with_load.to_dict())[-1] == "payload"
    marked = model.with_motor_entries("identified", {model.joints[0]: {"gain": 1.02}})
    assert marked.motors[model.joints[0]]["identified"] == {"gain": 1.02}
    assert "identified" not in model.motors[model.joints[0]]


def test_other_joints_are_refused(fitted, tmp_path):
    model, _, folder = fitted
    other = robot_from_urdf(folder / "chain.urdf", joints=list(model.joints[:2]))
    with pytest.raises(JointMismatchError, match="same --joints"):
        model.pinocchio_model(other)


def _content(model) -> dict:
    return to_jsonable(model.to_dict())


@pytest.mark.parametrize("edit, fragment", [
    (lambda c: c.pop("parameters"), "missing 'parameters'"),
    (lambda c: c.update(schema="sysid.params/0"), "expected 'sysid.params/2'"),
    (lambda c: c.update(links=c["links"][:1]), "3 joints but 1 links"),
    (lambda c: c["base_parameters"].update(E=[[1.0]]), "E has shape"),
    (lambda c: c["friction_model"]["terms"].pop(c["joints"][0]), "missing"),
    (lambda c: c["friction"].update(ghost={"fv": 1.0}), "not identified"),
])
def test_malformed_content_is_one_line_naming_the_file(fitted, tmp_path, edit, fragment):
    model, _, _ = fitted
    content = _content(model)
    edit(content)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(content))
    with pytest.raises(InputError) as info:
        IdentifiedModel.load(path)
    message = str(info.value)
    assert fragment in message and message.startswith(str(path)) and "\n" not in message


def test_missing_and_unparsable_files(tmp_path):
    with pytest.raises(InputError, match="params file not found; run sysid fit"):
        IdentifiedModel.load(tmp_path / "none.json")
    (tmp_path / "broken.json").write_text("{")
    with pytest.raises(InputError, match="cannot parse"):
        IdentifiedModel.load(tmp_path / "broken.json")


def test_older_files_without_optional_blocks_still_load(fitted):
    model, _, _ = fitted
    content = _content(model)
    for key in ("created", "robot_source", "limits", "locked_joints_deg"):
        content.pop(key)
    content["base_parameters"].pop("cov")
    loaded = IdentifiedModel.from_dict(content)
    assert loaded.base.cov is None and loaded.limits is None and loaded.locked_rad() == {}
    assert to_jsonable(loaded.to_dict()) == content  # nothing invented on the way back


def test_no_module_outside_export_reads_a_model_through_sysid_export():
    """Readers take the IdentifiedModel: outside sysid/export only the exporter itself is imported."""
    root = Path(__file__).resolve().parents[2] / "sysid"
    offenders = []
    for path in root.rglob("*.py"):
        if path.parent.name == "export":
            continue
        for line in path.read_text(encoding="utf-8").splitlines():
            found = re.match(r"\s*(from sysid\.export\S* import (.+)|import sysid\.export)", line)
            if found and (found.group(2) or "").strip() != "export_params":
                offenders.append(f"{path.relative_to(root)}: {line.strip()}")
    assert not offenders, offenders


def test_consumers_take_the_model_in_memory_or_from_file(fitted, tmp_path):
    """Runtime, export and report read the same numbers from the fit's record and from its file."""
    from sysid.export.engine_model import engine_dynamics
    from sysid.report import fitted_model
    from sysid.runtime.dynamics import identified_dynamics
    from sysid.runtime.gravity import GravityCompensation

    model, result, _ = fitted
    path = model.save(tmp_path / "params.json")
    robot = model.robot
    rng = np.random.default_rng(1)
    q, dq = rng.uniform(-1, 1, (2, 5, 3))
    a, b = identified_dynamics(robot, model), identified_dynamics(robot, path)
    for x, y in zip(a.momentum_terms_batch(q, dq), b.momentum_terms_batch(q, dq)):
        np.testing.assert_array_equal(x, y)
    np.testing.assert_array_equal(a.friction(dq), model.friction_torque(dq))
    np.testing.assert_array_equal(GravityCompensation.identified(model, robot).torque(q),
                                  GravityCompensation.identified(path, robot).torque(q))
    np.testing.assert_array_equal(engine_dynamics(robot, model, True).armature,
                                  engine_dynamics(robot, IdentifiedModel.load(path), True).armature)
    in_memory, from_file = fitted_model(model), fitted_model(json.loads(path.read_text()))
    np.testing.assert_array_equal(in_memory.phi, from_file.phi)
    assert in_memory.regressor.names == from_file.regressor.names == result.regressor.names
    assert in_memory.preprocessing == from_file.preprocessing


def test_export_takes_the_model_in_memory(fitted, tmp_path):
    from sysid.export import export_params

    model, _, _ = fitted
    path = model.save(tmp_path / "params.json")
    for fmt in ("urdf", "mjcf", "yaml"):
        export_params(model, fmt, tmp_path / f"memory.{fmt}", allow_inconsistent=True)
        export_params(path, fmt, tmp_path / f"file.{fmt}", allow_inconsistent=True)
    # the file holds the same model, so the exports agree but for the URDF's stored text (same kinematics)
    assert (tmp_path / "memory.yaml").read_text() == (tmp_path / "file.yaml").read_text()
    assert (tmp_path / "memory.mjcf").read_text() == (tmp_path / "file.mjcf").read_text()
