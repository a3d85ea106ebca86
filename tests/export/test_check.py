"""`sysid check`: physical or not, for bundled robots, vendor URDFs and broken files (sysid.model.physical)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sysid.model.physical import check_model, link_check

from tests.export.engines import ERD_ARMS, erd_robots
from tests.helpers import assert_one_line_error, random_chain_urdf, random_rotation, run_main

#: What `sysid check` finds in example-robot-data 6.0.0 (the table of docs/stages/export-check.md): every arm's URDF is physical.
NOT_PHYSICAL_ARMS: set[str] = set()
#: The Kinova Gen3 URDFs beside the real logs are not (README of /work/shared/real/kinova_gen3).
GEN3 = "/work/shared/real/kinova_gen3/gen3_7dof.urdf"


@pytest.mark.parametrize("robot", ["ever6", "vsa_torso"])
def test_bundled_robots_are_physical(robot):
    result = check_model(robot)
    assert result.physical, result.problems
    assert all(c.pseudo_inertia_eigenvalues[0] > 0 for c in result.links)


def test_every_example_robot_data_arm():
    rows = []
    for name, rel in ERD_ARMS.items():
        result = check_model(erd_robots() / rel)
        rows.append((name, result.physical, result.problems[:1]))
        print(f"| {name} | {'yes' if result.physical else 'no'} | {result.problems[:1]} |")  # the docs' table (-s)
    assert {name for name, physical, _ in rows if not physical} == NOT_PHYSICAL_ARMS


@pytest.mark.skipif(not __import__("pathlib").Path(GEN3).is_file(), reason="real Kinova Gen3 data not present")
def test_kinova_gen3_urdf_is_not_physical():
    result = check_model(GEN3)
    bad = {c.link for c in result.links if not c.physical}
    assert bad == {"base_link", "shoulder_link", "spherical_wrist_1_link"}  # shoulder_link: ixx > iyy + izz


def test_hand_broken_urdf_exits_2(tmp_path):
    text = random_chain_urdf(3, seed=4)
    good = tmp_path / "good.urdf"
    good.write_text(text)
    ok = run_main("check", str(good), "--json")
    assert ok.returncode == 0 and json.loads(ok.stdout)["physical"] is True
    broken = tmp_path / "broken.urdf"
    start = text.index('<link name="l2">')
    izz_at = text.index('izz="', start) + len('izz="')
    end = text.index('"', izz_at)
    broken.write_text(text[:izz_at] + "-0.0114" + text[end:])  # a by-hand run's r_link2 (negative izz)
    result = run_main("check", str(broken), "--json")
    assert result.returncode == 2
    report = json.loads(result.stdout)
    assert report["physical"] is False and any(p.startswith("l2:") for p in report["problems"])
    assert result.stderr.count("\n") == 1 and "l2" in result.stderr
    assert_one_line_error(run_main("check", str(tmp_path / "missing.urdf")), "missing.urdf")


def test_mjcf_refused_by_mujoco_is_not_physical(tmp_path):
    path = tmp_path / "bad.xml"
    path.write_text('<mujoco><worldbody><body name="b"><joint name="j" type="hinge" damping="-1"/>'
                    '<inertial pos="0 0 0" mass="1" diaginertia="1 1 3"/></body></worldbody></mujoco>')
    assert "balanceinertia" in check_model(path).refused
    path.write_text('<mujoco><worldbody><body name="b"><joint name="j" type="hinge" damping="-1" armature="0.1"/>'
                    '<inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/></body></worldbody></mujoco>')
    result = check_model(path)
    assert result.joints[0].armature == pytest.approx(0.1) and result.problems == ["j: negative damping -1"]


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_triangle_and_pseudo_inertia_agree(seed):
    """A link passes the triangle inequality (mass > 0) exactly when its pseudo-inertia is PSD."""
    rng = np.random.default_rng(seed)
    moments = rng.uniform(0.01, 1.0, 3)
    rot = random_rotation(rng)
    check = link_check("l", float(rng.uniform(0.1, 3)), rng.uniform(-0.2, 0.2, 3), rot @ np.diag(moments) @ rot.T)
    a, b, c = sorted(moments)
    assert check.physical == (a + b >= c)
    assert (check.pseudo_inertia_eigenvalues[0] >= -1e-12) == (a + b >= c)
