"""`sysid export --format urdf|mjcf` and `sysid check` from the command line (cli/fit_cmds.py, cli/check_cmds.py)."""

from __future__ import annotations

import json
import subprocess
import sys

import mujoco
import pytest

from tests.helpers import run_cli, run_main


def _by_hand_commands(readme: str) -> list[str]:
    block = readme.split("A complete run on the bundled robot, by hand:")[1].split("```bash")[1].split("```")[0]
    return [line.split("#")[0].strip() for line in block.strip().splitlines() if line.strip()]


@pytest.mark.slow
def test_readme_by_hand_pipeline_never_writes_negative_inertia(tmp_path):
    """The docs' by-hand run (Getting started), verbatim: its URDF loads in MuJoCo, or export refuses with the
    one-line reason."""
    from pathlib import Path

    page = (Path(__file__).resolve().parents[2] / "docs" / "getting-started.md").read_text()
    commands = _by_hand_commands(page)
    assert any("export" in c and "urdf" in c for c in commands)
    for command in commands:
        args = command.split()[1:]
        result = subprocess.run([sys.executable, "-m", "sysid_cli.app", *args], cwd=tmp_path, capture_output=True,
                                text=True, timeout=600)
        if args[0] == "export":
            out = tmp_path / args[args.index("-o") + 1]
            if result.returncode == 0:
                mujoco.MjModel.from_xml_path(str(out))
                assert json.loads(run_cli("check", str(out), "--json").stdout)["physical"]
            else:
                assert result.returncode == 2 and result.stderr.count("\n") == 1, result.stderr
                assert "--consistency lmi" in result.stderr and not out.exists()
                return
        else:
            assert result.returncode == 0, (command, result.stderr)


def test_check_json_and_exit_codes():
    ok = run_main("check", "ever6", "--json")
    assert ok.returncode == 0, ok.stderr
    report = json.loads(ok.stdout)
    assert report["physical"] and report["format"] == "urdf" and len(report["links"]) == 13
    text = run_main("check", "vsa_torso")
    assert text.returncode == 0 and "principal moments" in text.stdout


def test_export_mjcf_json_names_what_mujoco_cannot_express(tmp_path):
    from sysid.model import robot_from_urdf

    from tests.export.engines import fit_params
    from tests.helpers import random_chain_urdf

    urdf = tmp_path / "chain.urdf"
    urdf.write_text(random_chain_urdf(2, seed=12))
    robot = robot_from_urdf(urdf, {"defaults": {"gear_ratio": 10, "torque_constant": 0.1, "current_limit": 3.0}})
    path, _ = fit_params(robot, tmp_path, "lmi", seconds=6.0, terms=("fv", "fc", "fo"))
    out = tmp_path / "chain.xml"
    result = run_main("export", str(path), "--format", "mjcf", "-o", str(out), "--json")
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    assert any(line.startswith("torque offset fo") for line in summary["not_expressible"])
    assert any(line.startswith("Coulomb friction") for line in summary["not_expressible"])
    mj = mujoco.MjModel.from_xml_path(str(out))
    assert mj.actuator("j1_motor").ctrlrange[1] == pytest.approx(3.0 * 10 * 0.1, rel=1e-15)
    checked = run_main("check", str(out), "--json")
    assert checked.returncode == 0 and json.loads(checked.stdout)["format"] == "mjcf"
    assert_merge_needs_mjcf = run_main("export", str(path), "--format", "urdf", "--merge", str(out), "-o",
                                       str(tmp_path / "x.urdf"))
    assert assert_merge_needs_mjcf.returncode == 2 and "--format mjcf" in assert_merge_needs_mjcf.stderr


def test_check_of_a_params_json_says_to_export_it_first(tmp_path):
    from tests.helpers import assert_one_line_error

    params = tmp_path / "params.json"
    params.write_text('{"schema": "sysid.params/2"}\n')
    assert_one_line_error(run_main("check", str(params)), "a parameters file, not a model", "sysid export")
