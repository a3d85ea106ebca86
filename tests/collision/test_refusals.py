"""Collisions are refused like limit violations: excite (with an environment), record, reach."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sysid.errors import LimitViolationError
from sysid.model import load_robot, parse_joint_list
from tests.helpers import assert_one_line_error, run_main


def test_excite_refuses_a_paper_trajectory_that_hits_the_table_and_force_writes_it(tmp_path):
    env = tmp_path / "env.yaml"
    env.write_text("environment:\n  - {name: table, plane: {normal: [0, 0, 1], offset: -0.15}}\n")
    out = tmp_path / "traj.csv"
    refused = run_main("excite", "ever6", "-o", str(out), "--environment", str(env))
    assert_one_line_error(refused, "collides", "| table: penetration", "nothing written", "--force")
    assert any(line.startswith("sysid: warning: collision: ") for line in refused.stderr.splitlines())
    assert not out.exists() and not out.with_suffix(".json").exists()
    forced = run_main("excite", "ever6", "-o", str(out), "--environment", str(env), "--force", "--json")
    assert forced.returncode == 0, forced.stderr
    summary = json.loads(forced.stdout)
    assert summary["clearance_ok"] is False and summary["min_clearance_m"] < 0
    assert summary["min_clearance_pair"].endswith("| table")
    meta = json.loads(out.with_suffix(".json").read_text())
    assert meta["forced"] is True and meta["clearance_check"]["violations"]
    # the forced file is refused by the recorder with the same environment (nothing written)
    run = tmp_path / "run.mcap"
    recorded = run_main("record", "ever6", str(out), "-o", str(run), "--environment", str(env), "-q")
    assert_one_line_error(recorded, "collides", "| table: penetration")
    assert not run.exists() and not run.with_suffix(".mcap.partial").exists()


def test_the_paper_preset_reports_its_clearance():
    from sysid.excitation import design_excitation

    summary = design_excitation(load_robot("ever6"), "paper").summary()
    # upper arm (r = 0.04 m, axis at |y| = 0.215 m) beside the chest (half-width 0.13 m) at rest
    assert summary["clearance_ok"] and summary["min_clearance_m"] == pytest.approx(0.045, abs=1e-6)
    assert "chest" in summary["min_clearance_pair"]


def test_record_refuses_a_colliding_trajectory(tmp_path):
    from sysid.acquisition import record_sim
    from sysid.model.trajectory import Trajectory

    robot = load_robot("ever6", joints=parse_joint_list("all"))
    t = np.linspace(0.0, 1.0, 101)
    q = np.zeros((t.size, robot.dof))
    q[:, robot.joints.index("r_joint3")] = np.radians(-90.0)  # upper arm turned inward,
    q[:, robot.joints.index("r_joint4")] = np.radians(110.0)  # elbow flexed: the forearm is in the chest
    traj = Trajectory(t, q, np.zeros_like(q), np.zeros_like(q), robot.joints)
    out = tmp_path / "run.mcap"
    with pytest.raises(LimitViolationError, match="collides.*torso/chest"):
        record_sim(robot, traj, out)
    assert not out.exists()
