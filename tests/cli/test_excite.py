"""`sysid excite` from the command line (cli/excite_cmds.py).

One run goes through the console script's own process (stdout exactly one JSON object, whatever a
library prints); the others call the same ``main`` in this process (``run_main``).
"""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from sysid.model.trajectory_csv import read_trajectory

from tests.helpers import assert_one_line_error, random_chain_urdf, run_cli, run_main

SUMMARY_KEYS = {"condition_number", "duration_s", "peaks", "limits_ok", "log_det_information", "usage", "robot",
                "preset", "joints", "series_offset_s"}


def test_paper_preset_json_and_files(tmp_path):
    out = tmp_path / "traj.csv"
    result = run_cli("excite", "ever6", "-o", str(out), "--periods", "2", "--json")
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)  # stdout is exactly one JSON object
    assert SUMMARY_KEYS <= set(summary)
    assert summary["limits_ok"] is True and summary["preset"] == "paper"
    assert summary["condition_number"] > 1 and summary["duration_s"] == pytest.approx(2 * 4.002 + 4.0, abs=0.05)
    assert set(summary["peaks"]) == set(summary["joints"]) and len(summary["joints"]) == 6
    meta = json.loads((tmp_path / "traj.json").read_text())
    assert meta["condition_number"] == pytest.approx(summary["condition_number"], rel=1e-12)
    traj = read_trajectory(out)
    assert traj.n_samples == round(summary["duration_s"] * 100) + 1  # 100 Hz default, both ends included


def test_text_output_and_plot(tmp_path):
    result = run_main("excite", "ever6", "-o", str(tmp_path / "t.csv"), "--periods", "1", "--rate", "50",
                      "--plot", str(tmp_path / "t.png"))
    assert result.returncode == 0, result.stderr
    assert "condition number" in result.stdout and "limits: ok" in result.stdout and "wrote" in result.stdout
    assert (tmp_path / "t.png").read_bytes()[:4] == b"\x89PNG"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.csv", "t.json", "t.png"]


def test_paper_preset_not_available_on_vsa_torso(tmp_path):
    result = run_main("excite", "vsa_torso", "--preset", "paper", "-o", str(tmp_path / "t.csv"))
    assert_one_line_error(result, "preset 'paper'", "--preset optimized")
    assert list(tmp_path.iterdir()) == []


def test_random_preset_on_vsa_torso(tmp_path):
    # this random design comes 27.8 mm close to the torso box (r_link4) however far it is shrunk
    # towards its offsets: it cannot keep the default 30 mm, so this run asks for 20 mm
    result = run_main("excite", "vsa_torso", "--preset", "random", "--seed", "4", "--periods", "1", "-o",
                      str(tmp_path / "t.csv"), "--json", "--clearance", "0.02")
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    assert summary["limits_ok"] and len(summary["joints"]) == 8
    assert summary["clearance_status"] == "ok" and summary["min_clearance_m"] >= 0.02


def test_random_preset_missing_its_clearance_is_written_and_exits_3(tmp_path):
    # the same design against the default 30 mm: written (nothing touches), reported as missed, exit 3
    result = run_main("excite", "vsa_torso", "--preset", "random", "--seed", "4", "--periods", "1", "-o",
                      str(tmp_path / "t.csv"), "--json")
    assert result.returncode == 3, result.stderr
    summary = json.loads(result.stdout)
    assert summary["clearance_status"] == "missed" and summary["clearance_ok"] is False
    assert summary["clearance_threshold_m"] == 0.03 > summary["min_clearance_m"] > 0
    assert "misses its clearance" in result.stderr and "written despite collision" not in result.stderr
    assert (tmp_path / "t.csv").is_file()


def test_urdf_with_motors_and_joints(tmp_path):
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(random_chain_urdf(4, seed=8))
    motors = tmp_path / "motors.yaml"
    motors.write_text("defaults: {gear_ratio: 100, torque_constant: 0.05, limits: {acceleration: 10.0}}\n")
    out = tmp_path / "t.csv"
    result = run_main("excite", str(urdf), "--motors", str(motors), "--joints", "j1,j2,j4", "--lock", "j3=20",
                      "--preset", "random", "--harmonics", "3", "--omega-f", "1.0", "--periods", "1", "-o", str(out),
                      "--json")
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    assert summary["joints"] == ["j1", "j2", "j4"] and summary["n_harmonics"] == 3 and summary["omega_f"] == 1.0
    traj = read_trajectory(out)
    np.testing.assert_allclose(traj.dq[[0, -1]], 0.0, atol=1e-12)  # starts and ends at rest (round-off)


def test_violation_is_refused_line_by_line_unless_forced(tmp_path):
    motors = tmp_path / "slow.yaml"
    motors.write_text("defaults: {gear_ratio: 100, torque_constant: 0.0369, limits: {velocity: 0.5, "
                      "acceleration: 15.0}}\n")
    out = tmp_path / "out" / "t.csv"
    out.parent.mkdir()
    result = run_main("excite", "ever6", "--motors", str(motors), "--periods", "1", "-o", str(out))
    assert_one_line_error(result, "violates", "nothing written", "--force")
    warnings = [line for line in result.stderr.splitlines() if line.startswith("sysid: warning: limit violation:")]
    assert len(warnings) >= 6 and all("velocity" in w and "t=" in w and "limit ±0.5" in w for w in warnings)
    assert list(out.parent.iterdir()) == []  # nothing written
    forced = run_main("excite", "ever6", "--motors", str(motors), "--periods", "1", "-o", str(out), "--force",
                      "--json")
    assert forced.returncode == 0, forced.stderr
    assert json.loads(forced.stdout)["limits_ok"] is False and out.is_file()
    assert "written despite" in forced.stderr


@pytest.mark.parametrize("args,fragments", [
    (["--preset", "best"], ["--preset", "not one of", "optimized"]),  # a typed choice: click names the choices
    (["--rate", "0"], ["rate"]),
    (["--periods", "0"], ["periods"]),
    (["--harmonics", "3"], ["preset 'paper' fixes --harmonics"]),
    (["--joints", "r_joint9"], ["r_joint9"]),
])
def test_bad_options_are_one_line(tmp_path, args, fragments):
    result = run_main("excite", "ever6", "-o", str(tmp_path / "t.csv"), *args)
    assert_one_line_error(result, *fragments)
    assert list(tmp_path.iterdir()) == []


def test_bad_output_paths(tmp_path):
    assert_one_line_error(run_main("excite", "ever6", "-o", str(tmp_path / "t.txt")), ".csv")
    assert_one_line_error(run_main("excite", "ever6", "-o", str(tmp_path / "no" / "t.csv")), "does not exist")
    assert_one_line_error(run_main("excite", "ever6", "-o", str(tmp_path / "t.csv"), "--plot",
                                   str(tmp_path / "t.jpg")), ".png")


def test_optimized_preset_from_the_cli(tmp_path):
    out = tmp_path / "opt.csv"
    result = run_main("excite", "ever6", "--joints", "r_joint1,r_joint2,r_joint4", "--preset", "optimized",
                      "--time-limit", "6", "--periods", "2", "-o", str(out), "--json")
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    opt = summary["optimization"]
    print(f"\nCLI optimized, ever6 right arm: {opt['initial_condition_number']:.4g} -> "
          f"{opt['final_condition_number']:.4g} in {opt['total_s']:.1f} s ({opt['status']})")
    assert summary["limits_ok"] and opt["started_from"] == "paper"
    assert summary["condition_number"] == opt["final_condition_number"] < opt["initial_condition_number"]
    assert opt["total_s"] <= 6 + 2  # the budget, plus the last iteration and the final check
    meta = json.loads(out.with_suffix(".json").read_text())
    assert meta["optimization"]["kappa_surrogate_per_iteration"]  # how far it got, iteration by iteration
    # progress on stderr (one stage line off a terminal), stdout stays JSON
    assert re.search(r"^sysid excite: optimize the excitation \(time limit 6 s\): \d+\.\d s$", result.stderr, re.M)
