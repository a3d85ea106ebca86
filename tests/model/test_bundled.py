"""Every bundled robot loads and is sane; ever6 and vsa_torso match their sources."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
import yaml

from sysid.model import BUNDLED, DHRow, dh_chain_fk, robot_dir


@pytest.mark.parametrize("name", sorted(BUNDLED))
def test_every_bundled_entry(name):
    entry = BUNDLED[name]
    robot = entry.load()
    assert robot.name == name and robot.dof > 0
    assert set(entry.default_joints) <= set(robot.movable)
    for limits, motor in zip(robot.limits, robot.motors):
        assert motor is not None, "every bundled joint needs a motor to convert current"
        assert math.isfinite(limits.lower) and math.isfinite(limits.upper)
        assert all(math.isfinite(v) for v in (limits.velocity, limits.acceleration, limits.torque))
        assert limits.torque <= motor.torque_limit + 1e-9
    assert (robot_dir(name) / "README.md").is_file(), "assumptions must be documented beside the data"
    full = robot.select(joints=robot.movable)
    for jid in range(1, full.model.njoints):  # every link physically consistent
        inertia = full.model.inertias[jid]
        assert inertia.mass > 0
        eig = np.linalg.eigvalsh(inertia.inertia)
        assert eig.min() > 0 and 2 * eig.max() <= eig.sum() + 1e-12  # triangle inequality


# ------------------------------------------------------------------------------------- ever6
def _frame(robot, q_by_name: dict[str, float], frame: str) -> np.ndarray:
    model = robot.full_model
    data = model.createData()
    q = pin.neutral(model)
    for name, value in q_by_name.items():
        q[model.joints[model.getJointId(name)].idx_q] = value
    pin.framesForwardKinematics(model, data, q)
    return data.oMf[model.getFrameId(frame)].translation.copy()


def test_ever6_body_and_arm_dimensions(ever6):
    right = _frame(ever6, {}, "r_joint1")
    left = _frame(ever6, {}, "l_joint1")
    assert abs(left[1] - right[1]) == pytest.approx(0.350)  # body width 350 mm between the shoulders
    arm = np.linalg.norm(_frame(ever6, {}, "r_hand") - _frame(ever6, {}, "r_joint2"))
    assert arm == pytest.approx(0.700)  # total arm length 0.7 m, shoulder to hand tip
    assert all(m.gear_ratio == 100 for m in ever6.select(joints=ever6.movable).motors)  # Table 3


def test_ever6_table1_ranges(ever6):
    table1 = {"joint1": (-30, 80), "joint2": (0, 110), "joint4": (0, 110)}
    for name, limits in zip(ever6.joints, ever6.limits):
        lo, hi = table1[name[2:]]
        assert math.degrees(limits.lower) == pytest.approx(lo, abs=1e-4)
        assert math.degrees(limits.upper) == pytest.approx(hi, abs=1e-4)


def test_ever6_arms_are_mirror_images(ever6):
    rng = np.random.default_rng(3)
    full = ever6.select(joints=ever6.movable)
    lim = full.limit_arrays()
    for _ in range(20):
        angles = rng.uniform(lim["lower"][:6], lim["upper"][:6])  # l_joint1..6 share the right arm's ranges
        q_left = {f"l_joint{i + 1}": a for i, a in enumerate(angles)}
        q_right = {f"r_joint{i + 1}": a for i, a in enumerate(angles)}
        left = _frame(ever6, q_left, "l_hand")
        right = _frame(ever6, q_right, "r_hand")
        np.testing.assert_allclose(left, right * [1, -1, 1], atol=1e-12)  # mirror through y = 0


def test_ever6_table5_hug_postures(ever6):
    """Table 5 initial and final postures are inside the limits; the final one closes the arms."""
    full = ever6.select(joints=ever6.movable)
    lim = dict(zip(full.joints, full.limits))
    table5 = {"initial": (45, 30, -50, 30), "final": (45, 20, -50, 80)}
    hands = {}
    for pose, degs in table5.items():
        q = {}
        for side in "lr":
            for i, d in zip((1, 2, 3, 4), degs):
                name = f"{side}_joint{i}"
                assert lim[name].lower <= math.radians(d) <= lim[name].upper, (pose, name)
                q[name] = math.radians(d)
        hands[pose] = (_frame(ever6, q, "l_hand"), _frame(ever6, q, "r_hand"))
    gap = {pose: l[1] - r[1] for pose, (l, r) in hands.items()}
    assert gap["final"] < gap["initial"] - 0.3  # the hands close around the person
    assert all(h[0] > 0.3 for h in hands["final"])  # in front of the chest


# --------------------------------------------------------------------------------- vsa_torso
def _dh_config():
    return yaml.safe_load((robot_dir("vsa_torso") / "torso.yaml").read_text())


@pytest.mark.parametrize("arm", ["right", "left"])
def test_vsa_torso_fk_equals_product_of_dh_matrices(vsa_torso, arm):
    """Eq. 2.2-2.3 evaluated independently of the URDF equals pinocchio's frames of the model."""
    spec = _dh_config()["arms"][arm]
    rows = [DHRow(a, math.radians(al), d, math.radians(th)) for a, al, d, th in spec["dh"]]
    base = np.eye(4)
    base[:3, :3] = spec["base_rotation"]
    base[:3, 3] = spec["base_position"]
    prefix = spec["prefix"]
    rng = np.random.default_rng(11)
    for _ in range(25):
        q = rng.uniform(-math.pi, math.pi, 4)
        # independent evaluation of eq. 2.2 (no sysid code)
        frame = base.copy()
        for (a, al, d, th0), qi in zip(spec["dh"], q):
            th, al = math.radians(th0) + qi, math.radians(al)
            A = np.array([[math.cos(th), -math.sin(th) * math.cos(al), math.sin(th) * math.sin(al), a * math.cos(th)],
                          [math.sin(th), math.cos(th) * math.cos(al), -math.cos(th) * math.sin(al), a * math.sin(th)],
                          [0, math.sin(al), math.cos(al), d], [0, 0, 0, 1]])
            frame = frame @ A
        model = vsa_torso.full_model
        data = model.createData()
        qf = pin.neutral(model)
        for i, qi in enumerate(q):
            qf[model.joints[model.getJointId(f"{prefix}joint{i + 1}")].idx_q] = qi
        pin.framesForwardKinematics(model, data, qf)
        ee = data.oMf[model.getFrameId(f"{prefix}ee")]
        np.testing.assert_allclose(ee.homogeneous, frame, atol=1e-12)  # round-off only
        np.testing.assert_allclose(dh_chain_fk(rows, q, base)[-1], frame, atol=1e-12)


def test_vsa_torso_right_base_is_eq_2_13(vsa_torso):
    model = vsa_torso.full_model
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    joint1 = data.oMf[model.getFrameId("r_joint1")]
    # z of F_0 (the axis of joint 1) is the global y axis; x_0 is the global z axis (eq. 2.13)
    np.testing.assert_allclose(joint1.rotation[:, 2], [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(joint1.translation, [0, 0, 0], atol=1e-12)


def test_vsa_torso_arms_are_mirror_images(vsa_torso):
    rng = np.random.default_rng(5)
    model = vsa_torso.full_model
    data = model.createData()
    for _ in range(20):
        q = rng.uniform(-1.5, 1.5, 4)
        qf = pin.neutral(model)
        for i in range(4):
            qf[model.joints[model.getJointId(f"r_joint{i + 1}")].idx_q] = q[i]
            # the left arm's joints 1-3 turn the other way (torso.yaml)
            qf[model.joints[model.getJointId(f"l_joint{i + 1}")].idx_q] = q[i] * (1 if i == 3 else -1)
        pin.framesForwardKinematics(model, data, qf)
        right = data.oMf[model.getFrameId("r_ee")].translation
        left = data.oMf[model.getFrameId("l_ee")].translation
        np.testing.assert_allclose(left, [right[0], 0.64 - right[1], right[2]], atol=1e-12)
