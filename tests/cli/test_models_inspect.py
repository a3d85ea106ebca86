"""`sysid models` and `sysid inspect` (cli/model_cmds.py)."""

from __future__ import annotations

import json

import pytest

from sysid_cli.app import main

from tests.helpers import assert_one_line_error, random_chain_urdf, run_cli, run_main

KEYS = {"robot", "dof", "joints", "identified_joints", "n_standard", "n_base"}


def test_models_lists_every_bundled_robot(capsys):
    assert main(["models", "--json"]) == 0
    names = [r["name"] for r in json.loads(capsys.readouterr().out)["robots"]]
    assert names == ["ever6", "vsa_torso"]


@pytest.mark.parametrize("robot,dof,n_std,n_base", [("ever6", 6, 72, 46), ("vsa_torso", 8, 96, 64)])
def test_inspect_json_keys(capsys, robot, dof, n_std, n_base):
    assert main(["inspect", robot, "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert KEYS <= set(info)
    assert (info["robot"], info["dof"], info["n_standard"], info["n_base"]) == (robot, dof, n_std, n_base)
    assert [j["name"] for j in info["joints"]] == info["identified_joints"]
    assert all(j["motor"]["gear_ratio"] > 0 for j in info["joints"])


def test_inspect_text_and_options(capsys):
    assert main(["inspect", "ever6", "--joints", "r_joint1,r_joint2", "--lock", "r_joint4=30", "--base"]) == 0
    out = capsys.readouterr().out
    assert "2 identified of 12 movable joints" in out and "r_joint4=30.0" in out
    assert "r_link1.Iyy + 1*r_link2.Izz" in out  # a base combination is listed


def test_inspect_any_urdf_with_motors(tmp_path, capsys):
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(random_chain_urdf(4, seed=5))
    motors = tmp_path / "motors.yaml"
    motors.write_text("defaults: {gear_ratio: 80, torque_constant: 0.05, current_limit: 5}\n")
    assert main(["inspect", str(urdf), "--motors", str(motors), "--json", "--friction", "viscous"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["dof"] == 4 and info["n_standard"] == 44 and info["n_base"] == 3 + 21 + 4


@pytest.mark.parametrize("args,fragments", [
    (["inspect", "ever7"], ["unknown robot 'ever7'", "ever6"]),
    (["inspect", "missing.urdf"], ["missing.urdf", "not found"]),
    (["inspect", "ever6", "--joints", "r_joint9"], ["r_joint9"]),
    (["inspect", "ever6", "--lock", "r_joint3"], ["NAME=DEGREES"]),
])
def test_bad_input_is_one_line_exit_2(args, fragments):
    assert_one_line_error(run_main(*args), *fragments)


def test_bad_motors_files(tmp_path):
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(random_chain_urdf(2, seed=5))
    unknown = tmp_path / "unknown.yaml"
    unknown.write_text("joints: {elbow: {gear_ratio: 100, torque_constant: 0.05}}\n")
    assert_one_line_error(run_main("inspect", str(urdf), "--motors", str(unknown)), "unknown.yaml", "'elbow'")
    zero = tmp_path / "zero.yaml"
    zero.write_text("joints: {j1: {gear_ratio: 0, torque_constant: 0.05}}\n")
    assert_one_line_error(run_main("inspect", str(urdf), "--motors", str(zero)), "zero.yaml", "gear_ratio")
    k = tmp_path / "k.yaml"
    k.write_text("joints: {j2: {gear_ratio: 100, torque_constant: -1}}\n")
    assert_one_line_error(run_main("inspect", str(urdf), "--motors", str(k)), "k.yaml", "torque_constant")
    malformed = tmp_path / "broken.urdf"
    malformed.write_text("<robot name='x'><link name='a'/><link")
    assert_one_line_error(run_main("inspect", str(malformed)), "broken.urdf", "malformed URDF")


def test_prepare_builds_a_kernel_once_and_a_fit_then_finds_it(tmp_path, monkeypatch):
    """`sysid models --prepare`: built into the cache, found there the next time (through the
    index from the regressor's key), and used by the regressor of a fit of the same robot."""
    monkeypatch.setenv("SYSID_CACHE_DIR", str(tmp_path / "cache"))
    args = ("models", "--prepare", "ever6", "--joints", "r_joint1,r_joint2", "--json")
    first, second = run_cli(*args), run_cli(*args)
    assert first.returncode == 0 and second.returncode == 0, first.stderr + second.stderr
    built, again = json.loads(first.stdout)["prepared"][0], json.loads(second.stdout)["prepared"][0]
    assert not built["cached"] and again["cached"] and built["library"] == again["library"]
    assert len(list((tmp_path / "cache").glob("index_*.txt"))) == 1

    from sysid.model import load_robot
    from sysid.regressor import Regressor
    from sysid.regressor import kernel as kernel_module

    kernel_module._LOADED.clear()
    kernel = kernel_module.compiled_kernel(Regressor(load_robot("ever6", joints=["r_joint1", "r_joint2"])))
    assert kernel is not None and str(kernel.path) == built["library"]


def test_prepare_refuses_an_unknown_robot_or_term_in_one_line(tmp_path, monkeypatch):
    monkeypatch.setenv("SYSID_CACHE_DIR", str(tmp_path / "cache"))
    assert_one_line_error(run_main("models", "--prepare", "nosuch"), "nosuch")
    assert_one_line_error(run_main("models", "--prepare", "ever6", "--friction", "viscous,bogus"), "bogus")
