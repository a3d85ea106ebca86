"""Non-finite URDF inertials and mimic joints (sysid/model/urdf_checks.py, sysid/model/robot.py)."""

from __future__ import annotations

import pytest

from sysid.errors import JointMismatchError, ModelError
from sysid.model.urdf_checks import check_inertials, mimic_joints
from tests.helpers import random_chain_urdf


@pytest.mark.parametrize("old,new,what", [('<mass value="', '<mass value="nan" x="', "mass 'nan'"),
                                          ('<mass value="', '<mass value="inf" x="', "mass 'inf'"),
                                          ('<mass value="', '<mass value="-1" x="', "mass '-1'"),
                                          ('ixx="', 'ixx="nan" x="', "ixx='nan'"),
                                          ('xyz="-0.1', 'xyz="nan -0.1', "origin xyz")])
def test_a_non_finite_inertial_is_refused_naming_the_link(old: str, new: str, what: str) -> None:
    text = random_chain_urdf(3, seed=1)
    check_inertials(text, "arm.urdf")  # the file as generated is fine
    with pytest.raises(ModelError, match=f"arm.urdf: link 'l1': inertia.*{what}|arm.urdf: link 'l1': .*{what}"):
        check_inertials(text.replace(old, new, 1), "arm.urdf")


def test_a_mimic_joint_is_locked_by_default_and_refused_in_joints() -> None:
    from sysid.model import robot_from_urdf

    text = random_chain_urdf(3, seed=1)
    head, sep, tail = text.partition('<joint name="j3"')
    close = tail.index("</joint>")
    text = head + sep + tail[:close] + '<mimic joint="j2" multiplier="1"/>' + tail[close:]
    assert mimic_joints(text) == {"j3": "j2"}
    robot = robot_from_urdf(text, None)
    assert robot.joints == ("j1", "j2") and "j3" in robot.locked
    with pytest.raises(JointMismatchError, match="j3 mimics j2"):
        robot_from_urdf(text, None, joints=["j1", "j3"])
