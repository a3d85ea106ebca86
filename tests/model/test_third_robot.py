"""Worked example: a third robot added at run time, then excite -> record -> fit on it, library calls only.

The robot is example-robot-data's UR3 (a URDF sysid did not write), registered with
:func:`sysid.model.registry.register_robot` as one :class:`~sysid.model.bundled.BundledRobot`
entry: a build function and its default joints. Nothing else in the tree is edited; what the
stages ask about a robot (default joints, the paper's preset, scenario arms, DH tables) the
entry answers, and for this robot it answers "not defined" in one line.
"""

from __future__ import annotations

import pytest

from sysid.errors import InputError
from sysid.model.bundled import BundledRobot, bundled_names
from sysid.model.registry import load_robot, register_robot, scenario_arms, unregister_robot
from sysid.model.robot import robot_from_urdf

from tests.export.engines import ERD_ARMS, VENDOR_MOTORS, erd_robots

NAME = "ur3_erd"
#: shoulder and elbow identified, the wrist locked at 0: three joints keep the example to seconds
JOINTS = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint")


@pytest.fixture()
def ur3():
    urdf = erd_robots() / ERD_ARMS["ur3"]

    def build(joints: tuple[str, ...]):
        return robot_from_urdf(urdf, VENDOR_MOTORS, joints=joints or None, name=NAME, source=f"registered:{NAME}")

    register_robot(BundledRobot(NAME, "UR3 (example-robot-data), vendor motors 100:1", JOINTS, build))
    try:
        yield load_robot(NAME)
    finally:
        unregister_robot(NAME)
    assert NAME not in bundled_names()


def test_a_registered_robot_runs_excite_record_fit(ur3, tmp_path):
    from sysid.acquisition import SimSettings, record_sim
    from sysid.estimation import FitSettings
    from sysid.pipeline.fit_job import run_fit
    from sysid.excitation import excite

    assert ur3.joints == JOINTS and NAME in bundled_names()  # the entry's default joints
    with pytest.raises(InputError, match="already registered"):
        register_robot(BundledRobot(NAME, "again", (), lambda joints: ur3))

    design = excite(ur3, tmp_path / "traj.csv", "random", periods=1, rate=50)
    rec = record_sim(ur3, design, tmp_path / "run.mcap", SimSettings(seed=0))  # the design in memory
    fit = run_fit(ur3, [tmp_path / "run.mcap"], [], FitSettings(), tmp_path / "params.json", progress=False)

    # the QP answered by the active set with a verified KKT point, no solver warning; consistent links
    assert (fit["solver"], fit["solver_status"]) == ("active-set", "KKT point") and fit["kkt_residual"] <= 1e-7
    assert not [w for w in fit["warnings"] if w.startswith("qp-status")] and fit["physically_consistent"]
    assert fit["robot"] == NAME and tuple(fit["joints"]) == JOINTS and (tmp_path / "params.json").is_file()
    floor = float(rec.torque_noise_floor.max())  # N·K·σ of the simulated current noise [N·m]
    # a fit that explains everything but the sensor noise leaves a residual at the noise floor;
    # 20 % above it allows the low-pass processing and the tanh Coulomb model the truth draws from
    assert fit["rmse_total"] < 1.2 * floor, (fit["rmse_total"], floor)

    # the command line knows it too (in this process): no motors file, its build holds the motors
    from sysid.pipeline.fit_job import motors_file_of
    from sysid_cli.app import main

    assert motors_file_of(NAME, None) is None and motors_file_of("ever6", None).name == "motors.yaml"
    assert main(["fit", NAME, str(tmp_path / "run.mcap"), "-o", str(tmp_path / "cli.json"), "--json"]) == 0
    assert (tmp_path / "cli.json").is_file()


def test_what_the_entry_does_not_declare_is_refused_in_one_line(ur3):
    from sysid.excitation import paper_series
    from sysid.kinematics import arm_chain

    with pytest.raises(InputError, match="preset 'paper' is defined for ever6 only.*'ur3_erd'"):
        paper_series(ur3)
    with pytest.raises(InputError, match="no joint assignment for robot 'ur3_erd'"):
        scenario_arms(NAME, "handshake")
    with pytest.raises(InputError, match="no DH arm tables"):
        arm_chain("right", NAME)
