"""Issue 24's plausibility checks on example-robot-data's UR5, its URDF copied to a scratch folder."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
import yaml

from tests.export.engines import erd_robots
from tests.foreign.checks_plausibility import check_heavy_link_flagged, check_ma_log_refused

UR5 = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint", "wrist_3_joint")


def _drive(k: float, rotor: float, amps: float) -> dict:
    return {"gear_ratio": 101, "torque_constant": k, "rotor_inertia": rotor, "current_limit": amps,
            "friction": {"viscous": 1.0, "coulomb": 1.0}}


@pytest.fixture
def ur5(tmp_path: Path) -> tuple[Path, Path]:
    """ur5_robot.urdf and a plausible motors.yaml (101:1, 12 A / 5 A) in an empty folder."""
    urdf = tmp_path / "ur5_robot.urdf"
    shutil.copyfile(erd_robots() / "ur_description/urdf/ur5_robot.urdf", urdf)
    motors = tmp_path / "motors.yaml"
    motors.write_text(yaml.safe_dump({"joints": {**{j: _drive(0.125, 6.6e-5, 12.0) for j in UR5[:3]},
                                                 **{j: _drive(0.0625, 1.3e-5, 5.0) for j in UR5[3:]}}}))
    return urdf, motors


@pytest.mark.slow  # ~5 s: the foreign-arm tier's default test calls check_ma_log_refused
def test_ur5_current_in_ma_is_refused_naming_the_column(ur5, tmp_path: Path) -> None:
    line = check_ma_log_refused(*ur5, tmp_path)
    assert "current limit 12 A" in line or "current limit 5 A" in line, line


@pytest.mark.slow
def test_ur5_link_five_times_heavier_is_flagged_and_its_export_fails_check(ur5, tmp_path: Path) -> None:
    assert check_heavy_link_flagged(*ur5, tmp_path) == "upper_arm_link"
