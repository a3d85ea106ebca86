"""Exports loaded by engines that are not sysid: pinocchio and MuJoCo (sysid.export)."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from sysid.errors import InputError
from sysid.export import export_params
from sysid.regressor.identified import IdentifiedModel
from sysid.model import load_robot, robot_from_urdf

from tests.export.engines import ERD_ARMS, VENDOR_MOTORS, erd_robots, fit_params, friction_not_in_mujoco, mujoco_inverse
from tests.helpers import smooth_motion

CASES = {
    "ever6": lambda: load_robot("ever6"),
    "ever6_all": lambda: load_robot("ever6").select(load_robot("ever6").movable),
    "vsa_torso": lambda: load_robot("vsa_torso"),
    "panda": lambda: robot_from_urdf(erd_robots() / ERD_ARMS["panda"], VENDOR_MOTORS,
                                     joints=[f"panda_joint{i}" for i in range(1, 8)]),
    # ur5 is not here: its LMI fit is infeasible (ipopt) with the default 30 % bounds, with or without the margin
    "xarm7": lambda: robot_from_urdf(erd_robots() / ERD_ARMS["xarm7"], VENDOR_MOTORS),
}
FAST = {("ever6", "lmi"), ("ever6", "none")}


def _params(case: str, consistency: str, factory, noise: float | None = None):
    """The fit of a case (12 s log, 0.05 N·m noise), once per session."""
    noise = 0.05 if noise is None else noise
    key = (case, consistency, noise)
    if key not in _params.cache:
        folder = factory.mktemp(f"{case}_{consistency}")
        robot = CASES[case]()
        path, result = fit_params(robot, folder, consistency, noise=noise)
        _params.cache[key] = (robot, path, result, folder)
    return _params.cache[key]


_params.cache = {}


def _matrix():
    for case in CASES:
        for consistency in ("none", "lmi"):
            marks = [] if (case, consistency) in FAST else [pytest.mark.slow]
            yield pytest.param(case, consistency, marks=marks, id=f"{case}-{consistency}")


def _export_or_refusal(path, fmt, out):
    """Export; a refusal must be the one-line reason naming the link and the fix."""
    try:
        return export_params(path, fmt, out)
    except InputError as exc:
        message = str(exc)
        assert "\n" not in message and "--consistency lmi" in message and "link" in message, message
        assert not out.exists()
        return None


@pytest.mark.parametrize("case,consistency", list(_matrix()))
def test_exports_load_in_pinocchio_and_mujoco(case, consistency, tmp_path_factory):
    robot, path, result, folder = _params(case, consistency, tmp_path_factory)
    urdf, mjcf = folder / "identified.urdf", folder / "identified.xml"
    summary = _export_or_refusal(path, "urdf", urdf)
    if consistency == "lmi":  # consistent by construction: never refused, nothing projected beyond round-off
        assert summary is not None and summary["inconsistent"] == []
        assert summary["projection_cost_nm"] < 1e-6
        # the LMI's own margin (J ⪰ 1e-7 of the nominal scale) keeps every link off the boundary: none is moved,
        # only friction round-off (ipopt's -1e-9) is projected
        assert not set(summary["projected"]) & set(robot.link_names)
    if summary is None:
        # The plain QP's standard parameters are one point of the base parameters' null space (pulled to nominal):
        # measured outside the cone for every case here, even on a noise-free log. Refused in one line; written
        # on request, pinocchio loads it and MuJoCo refuses the non-physical body.
        assert not result.physically_consistent
        forced = export_params(path, "urdf", urdf, allow_inconsistent=True)
        assert forced["inconsistent"]
        pin.buildModelFromUrdf(str(urdf))
        with pytest.raises(ValueError, match="inertia|mass"):
            mujoco.MjModel.from_xml_path(str(urdf))
        return
    model = pin.buildModelFromUrdf(str(urdf))
    assert [model.names[i] for i in range(1, model.njoints)] == list(robot.joints)
    mj = mujoco.MjModel.from_xml_path(str(urdf))  # raises on any non-physical body
    assert mj.njnt == robot.dof
    assert export_params(path, "mjcf", mjcf)["format"] == "mjcf"
    mj = mujoco.MjModel.from_xml_path(str(mjcf))
    assert mj.nu == robot.dof and mj.njnt == robot.dof
    params = IdentifiedModel.load(path)
    arm = np.array([mj.dof_armature[mj.jnt_dofadr[mj.joint(j).id]] for j in robot.joints])
    np.testing.assert_allclose(arm, params.armature(), rtol=1e-15)  # written with 17 digits
    # the inverse-dynamics round trip on the fitted motion: MuJoCo (armature, damping) + the tanh Coulomb term
    _, q, dq, ddq = smooth_motion(robot, 2.0, 0.01, seed=7)
    predicted = result.predict(q, dq, ddq)
    mujoco_tau = mujoco_inverse(mjcf, robot.joints, q, dq, ddq) + friction_not_in_mujoco(path, dq)
    scale = float(np.max(np.abs(predicted)))
    # 1e-6 of the torque scale: the export moves boundary links by 1e-9 of their inertia and writes 17 digits;
    # what is left is MuJoCo's and pinocchio's round-off.
    assert np.max(np.abs(mujoco_tau - predicted)) <= 1e-6 * scale


def test_ever6_mjcf_holds_the_dynamics(tmp_path_factory):
    robot, path, _, folder = _params("ever6", "lmi", tmp_path_factory)
    out = folder / "dyn.xml"
    export_params(path, "mjcf", out)
    mj = mujoco.MjModel.from_xml_path(str(out))
    params = IdentifiedModel.load(path)
    fr = params.friction_arrays()
    motors = params.motors
    for k, joint in enumerate(robot.joints):
        dof = mj.jnt_dofadr[mj.joint(joint).id]
        assert mj.dof_damping[dof] == max(fr["fv"][k], 0.0) and mj.dof_frictionloss[dof] == max(fr["fc"][k], 0.0)
        lim = robot.limits[k]
        np.testing.assert_allclose(mj.jnt_range[mj.joint(joint).id], [lim.lower, lim.upper], rtol=1e-15)
        motor = motors[joint]
        tau_max = motor["current_limit"] * motor["gear_ratio"] * motor["torque_constant"]
        np.testing.assert_allclose(mj.actuator(f"{joint}_motor").ctrlrange, [-tau_max, tau_max], rtol=1e-15)
    text = out.read_text()
    assert "not expressible in MuJoCo: Coulomb friction" in text and "sha256" in text


def _simulate(mjcf, robot, log, params_path, coulomb: str) -> float:
    """Largest |q_mujoco − q_logged| [rad] over 1 s of open-loop simulation at 1 kHz from the logged state at
    2 s, driven by the logged torque (linearly interpolated between the 100 Hz samples)."""
    from sysid.regressor import coulomb_shape

    mj = mujoco.MjModel.from_xml_path(str(mjcf))
    mj.opt.timestep = 1e-3
    mj.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    fr = IdentifiedModel.load(params_path).friction_arrays()
    if coulomb == "tanh":  # sysid's law instead of MuJoCo's frictionloss constraint
        mj.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_FRICTIONLOSS
    data = mujoco.MjData(mj)
    qadr = [mj.jnt_qposadr[mj.joint(j).id] for j in robot.joints]
    vadr = [mj.jnt_dofadr[mj.joint(j).id] for j in robot.joints]
    act = [mj.actuator(f"{j}_motor").id for j in robot.joints]
    start = 200
    data.qpos[qadr], data.qvel[vadr] = log.q[start], log.dq[start]
    worst = 0.0
    for step in range(1000):
        t = log.t[start] + step * 1e-3
        data.ctrl[act] = [np.interp(t, log.t, log.tau[:, j]) for j in range(robot.dof)]
        if coulomb == "tanh":
            data.qfrc_applied[vadr] = -fr["fc"] * coulomb_shape(data.qvel[vadr], fr["eps"][0])
        mujoco.mj_step(mj, data)
        logged = [np.interp(t + 1e-3, log.t, log.q[:, j]) for j in range(robot.dof)]
        worst = max(worst, float(np.max(np.abs(data.qpos[qadr] - logged))))
    return worst


def test_forward_simulation_follows_the_log(tmp_path_factory):
    """MuJoCo, driven open loop by the logged torque for 1 s, stays near the logged motion.

    Open loop, errors only grow: the logged torque carries 0.05 N·m of white noise, the identified model is
    not the truth that made the log, and the torque is interpolated between 10 ms samples. Measured: 0.54 deg
    with sysid's tanh Coulomb law applied, 2.0 deg with the exported frictionloss (MuJoCo's soft dry-friction
    constraint sticks and slips differently from tanh(dq/0.05) near reversals). Tolerances: 1 and 3 deg."""
    from sysid.dataset import read_dataset

    robot, path, _, folder = _params("ever6", "lmi", tmp_path_factory)
    out = folder / "sim.xml"
    export_params(path, "mjcf", out)
    log = read_dataset(folder / "run.mcap")
    assert _simulate(out, robot, log, path, "tanh") < np.radians(1.0)
    assert _simulate(out, robot, log, path, "frictionloss") < np.radians(3.0)


def test_payload_is_the_same_body_in_mjcf_and_urdf(tmp_path_factory):
    """A fitted payload (params.json ``payload``) exported both ways moves the torque by the same amount:
    MuJoCo's inverse dynamics of the MJCF with and without the load against pinocchio's RNEA of the URDFs."""
    robot, path, _, folder = _params("ever6", "lmi", tmp_path_factory)
    content = json.loads(path.read_text())
    link = robot.link_names[robot.joints.index("r_joint4")]
    inertia = np.array([[4e-3, 2e-4, -1e-4], [2e-4, 3e-3, 3e-4], [-1e-4, 3e-4, 2e-3]])
    content["payload"] = {"link": link, "mass": 1.2, "com": [0.02, -0.01, 0.05], "inertia": inertia.tolist(),
                          "std": {"mass": 0.01}}
    loaded = folder / "payload.json"
    loaded.write_text(json.dumps(content))
    files = {}
    for name, source in (("bare", path), ("loaded", loaded)):
        for fmt, suffix in (("urdf", "urdf"), ("mjcf", "xml")):
            files[name, fmt] = folder / f"{name}_payload_test.{suffix}"
            export_params(source, fmt, files[name, fmt])
    _, q, dq, ddq = smooth_motion(robot, 1.0, 0.01, seed=3)
    mj_delta = (mujoco_inverse(files["loaded", "mjcf"], robot.joints, q, dq, ddq)
                - mujoco_inverse(files["bare", "mjcf"], robot.joints, q, dq, ddq))

    def rnea(urdf):
        model = pin.buildModelFromUrdf(str(urdf))
        data = model.createData()
        return np.array([pin.rnea(model, data, *row) for row in zip(q, dq, ddq)])

    pin_delta = rnea(files["loaded", "urdf"]) - rnea(files["bare", "urdf"])
    assert np.max(np.abs(pin_delta)) > 0.1  # a 1.2 kg load on the forearm is felt at every joint of its arm
    # two engines, the same load: equal to round-off of 17-digit numbers (1e-9 of the torque change)
    np.testing.assert_allclose(mj_delta, pin_delta, atol=1e-9 * np.max(np.abs(pin_delta)))
    assert mujoco.MjModel.from_xml_path(str(files["loaded", "mjcf"])).body(f"{link}_payload").mass[0] == 1.2
