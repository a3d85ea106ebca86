"""What a registry entry declares about its robot (sysid.model.bundled, sysid.model.registry)."""

from __future__ import annotations

import pytest

from sysid.errors import InputError, ModelError
from sysid.model.bundled import BUNDLED, BundledRobot, PaperArm
from sysid.model.registry import DEMO_ROBOT, dh_arm_tables, register_robot, robot_entry, scenario_arms


@pytest.mark.parametrize("name", sorted(BUNDLED))
def test_every_declared_joint_and_frame_exists_on_the_robot(name):
    entry = BUNDLED[name]
    robot = entry.load(())
    frames = {f.name for f in robot.full_model.frames}
    for arm in entry.paper_arms.values():
        assert set(arm.joints.values()) <= set(robot.movable), name
        assert {arm.hand, *arm.contact_frames, *arm.drawn_frames} - {""} <= frames, name
    for arms in entry.scenario_arms.values():
        assert set(arms) <= set(entry.paper_arms)
    if entry.dh_tables:
        _, tables = dh_arm_tables(name)
        chain_joints = {j for arm in tables["arms"].values() for j in (f"{arm['prefix']}joint{i}"
                                                                        for i in range(1, len(arm["dh"]) + 1))}
        assert chain_joints <= set(robot.movable)


def test_one_demo_robot_and_the_entries_answers():
    assert [n for n, e in BUNDLED.items() if e.demo] == [DEMO_ROBOT]
    entry = robot_entry(DEMO_ROBOT)
    hug = scenario_arms(DEMO_ROBOT, "hug")
    assert len(hug) == 2 and all(a.joint(3) for a in hug)  # the hug locks joint 3 of each arm
    assert entry.paper_number(hug[0].joint(4)) == 4 and entry.paper_number("no_such_joint") is None
    assert robot_entry("no_such_robot") is None
    assert dh_arm_tables()[0] in BUNDLED  # the first entry with DH tables


def test_entries_refuse_inconsistent_declarations():
    arm = PaperArm({1: "a", 2: "b"})
    with pytest.raises(ModelError, match="paper's joint 4"):
        arm.joint(4)
    with pytest.raises(ValueError, match="distinct joint names"):
        PaperArm({1: "a", 2: "a"})
    with pytest.raises(ValueError, match="not among its paper arms"):
        BundledRobot("x", "x", (), lambda joints: None, paper_arms={"right": arm}, scenario_arms={"hug": ("left",)})
    with pytest.raises(InputError, match="already registered"):
        register_robot(BUNDLED[DEMO_ROBOT])
    with pytest.raises(InputError, match="no DH arm tables"):
        dh_arm_tables(DEMO_ROBOT)
