"""sysid.model.engine_load on a user's URDF: package:// meshes found for pinocchio, MuJoCo's load said as not done."""

from __future__ import annotations

import shutil

from tests.export.engines import ERD_ARMS, erd_robots


def test_a_copied_ur5_loads_in_pinocchio_with_its_meshes_and_mujoco_is_said_not_loaded(tmp_path):
    from sysid.model.engine_load import load_everywhere

    urdf = tmp_path / "ur5_robot.urdf"
    shutil.copy(erd_robots() / ERD_ARMS["ur5"], urdf)
    mj, pin_load = load_everywhere(urdf, "urdf")
    # the copy's meshes are package:// URIs: found where sysid's collision check finds them (the
    # environment's installed share/ folders), so pinocchio builds every collision object (7 meshes and
    # the base's box on this URDF)
    assert pin_load.ok and pin_load.counts["collision objects"] >= 7, pin_load.line()
    # MuJoCo resolves no package:// URI: not loaded, and said so (neither ok nor a refusal)
    assert not mj.ok and mj.skipped and "package://" in mj.line() and mj.line().startswith("NOT loaded")


def test_check_of_a_copied_ur5_says_what_it_did_not_load(tmp_path):
    from tests.fuzz.harness import check_cli

    urdf = tmp_path / "ur5_robot.urdf"
    shutil.copy(erd_robots() / ERD_ARMS["ur5"], urdf)
    result = check_cli("check ur5", ["check", str(urdf)])
    verdict = result.out.strip().splitlines()[-1]
    assert result.rc == 0 and "loads in pinocchio" in verdict and "NOT loaded in mujoco" in verdict, result.out
