"""The own-arm path of a user who brings an arm sysid does not bundle, run through the CLI.

:func:`prepare_arm` does what the README asks of such a user: copy the arm's URDF (here from
example-robot-data) into an empty folder and write a motors.yaml beside it. :func:`run_own_arm`
then runs, with the CLI's own entry point (in-process, so the test pays the imports once),
excite (``--preset optimized``) → record → fit → replay (``-o replay.mcap``) → report → export
URDF and MJCF → check → replay again with ``--motors`` and with the nominal model, and keeps every step's exit code, stdout and stderr in an
:class:`OwnArmRun` for the test functions to judge. Nothing here asserts: a step that fails is
recorded as it failed.

The motors are plausible for each arm (gear ratios of its harmonic drives, torque constants
whose N·K·I_max covers the URDF's effort limit, rotor inertias giving armatures of 0.05–0.7
kg·m², nominal friction of a few N·m); the simulated robot draws its true parameters around
them, as it does for a bundled robot.
"""

from __future__ import annotations

import contextlib
import io
import json
import shutil
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from tests.export.engines import erd_robots

__all__ = ["ARMS", "Arm", "OwnArmRun", "Step", "prepare_arm", "run_own_arm", "sysid"]


def _drive(gear: float, k: float, rotor: float, amps: float, viscous: float, coulomb: float) -> dict[str, Any]:
    return {"gear_ratio": gear, "torque_constant": k, "rotor_inertia": rotor, "current_limit": amps,
            "friction": {"viscous": viscous, "coulomb": coulomb}}


@dataclass(frozen=True)
class Arm:
    """One arm of the tier.

    Attributes:
        name: short name (the test id).
        urdf: its URDF under example-robot-data's ``robots/``.
        motors: the motors.yaml content the user writes.
        joints: ``--joints`` (None: every movable joint).
    """

    name: str
    urdf: str
    motors: dict[str, Any]
    joints: tuple[str, ...] | None = None

    @property
    def urdf_name(self) -> str:
        """The URDF's file name in the user's folder."""
        return Path(self.urdf).name

    def joint_args(self) -> list[str]:
        """``--joints a,b,c`` or nothing."""
        return [] if self.joints is None else ["--joints", ",".join(self.joints)]


_UR5 = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint", "wrist_3_joint")
_PANDA = tuple(f"panda_joint{k}" for k in range(1, 8))
_XARM = tuple(f"joint{k}" for k in range(1, 8))

#: The tier's arms: UR5 and Panda (the issue's), and the xArm 7 (7 mesh collision links).
ARMS: dict[str, Arm] = {
    # UR5: 101:1 harmonic drives; N·K·I_max = 151.5 N·m (shoulder, elbow) and 31.6 N·m (wrist) over the
    # URDF's 150 / 28 N·m; armature 101²·6.6e-5 = 0.67 kg·m² (the figure the issue quotes)
    "ur5": Arm("ur5", "ur_description/urdf/ur5_robot.urdf", {"joints": {
        **{j: _drive(101, 0.125, 6.6e-5, 12.0, 2.0, 3.0) for j in _UR5[:3]},
        **{j: _drive(101, 0.0625, 1.3e-5, 5.0, 0.5, 0.8) for j in _UR5[3:]}}}),
    # Panda: 100:1; 90 N·m over the 87 N·m of joints 1-4, 12.8 over the 12 N·m of 5-7; the fingers stay locked
    "panda": Arm("panda", "panda_description/urdf/panda.urdf", {"joints": {
        **{j: _drive(100, 0.1, 2.0e-5, 9.0, 1.0, 1.5) for j in _PANDA[:4]},
        **{j: _drive(100, 0.04, 5.0e-6, 3.2, 0.3, 0.5) for j in _PANDA[4:]}}}, _PANDA),
    # xArm 7: 100:1; 55 / 31.5 / 21 N·m over the URDF's 50 / 30 / 20 N·m
    "xarm7": Arm("xarm7", "xarm_description/urdf/xarm7.urdf", {"joints": {
        **{j: _drive(100, 0.1, 1.5e-5, 5.5, 1.0, 1.2) for j in _XARM[:2]},
        **{j: _drive(100, 0.07, 1.0e-5, 4.5, 0.6, 0.8) for j in _XARM[2:5]},
        **{j: _drive(100, 0.05, 5.0e-6, 4.2, 0.3, 0.5) for j in _XARM[5:]}}}),
}


@dataclass(frozen=True)
class Step:
    """One CLI call: its arguments, exit code and output."""

    argv: tuple[str, ...]
    rc: int
    stdout: str
    stderr: str

    @property
    def json(self) -> Any:
        """The ``--json`` object it printed."""
        return json.loads(self.stdout)

    def warnings(self) -> list[str]:
        """Its ``sysid: warning:`` lines."""
        return [line for line in self.stderr.splitlines() if line.startswith("sysid: warning:")]


def sysid(*args: str | Path) -> Step:
    """Run ``sysid ARGS`` through the CLI's entry point in this process, output captured.

    Every warning is shown (not once per process) and the warning display the CLI installs is
    put back afterwards. A crash (an exception the CLI does not turn into its one line) is kept
    as a process would show it: exit code 1 and the traceback on stderr, and the run goes on.
    """
    import traceback

    from sysid_cli.app import main

    argv = tuple(str(a) for a in args)
    out, err = io.StringIO(), io.StringIO()
    with warnings.catch_warnings(), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        warnings.simplefilter("always")
        try:
            rc = main(list(argv))
        except Exception:  # noqa: BLE001 - a crash is a result the tests judge, not the fixture's failure
            traceback.print_exc()
            rc = 1
    return Step(argv, rc, out.getvalue(), err.getvalue())


def prepare_arm(arm: Arm, folder: Path) -> Path:
    """Copy the arm's URDF into ``folder`` and write its motors.yaml there, as a user would; the URDF's path."""
    folder.mkdir(parents=True, exist_ok=True)
    urdf = folder / arm.urdf_name
    shutil.copyfile(erd_robots() / arm.urdf, urdf)
    (folder / "motors.yaml").write_text(yaml.safe_dump(arm.motors, sort_keys=False), encoding="utf-8")
    return urdf


@dataclass
class OwnArmRun:
    """The folder of one arm's run and every step's :class:`Step`, by name."""

    arm: Arm
    folder: Path
    steps: dict[str, Step] = field(default_factory=dict)

    @property
    def urdf(self) -> Path:
        return self.folder / self.arm.urdf_name

    @property
    def motors(self) -> Path:
        return self.folder / "motors.yaml"

    def path(self, name: str) -> Path:
        """A file of the run folder."""
        return self.folder / name

    def run(self, name: str, *args: str | Path) -> Step:
        """Run one step and keep it under ``name``."""
        self.steps[name] = step = sysid(*args)
        return step


def run_own_arm(arm: Arm, folder: Path, periods: int = 1, max_iter: int = 10) -> OwnArmRun:
    """The whole own-arm path in ``folder`` (see the module docstring); short by default.

    Args:
        arm: the arm.
        folder: an empty scratch folder.
        periods: whole Fourier periods of the excitation (4 s each at the default ω_f).
        max_iter: iterations of the excitation optimiser (its stopping rule).
    """
    prepare_arm(arm, folder)
    run = OwnArmRun(arm, folder)
    robot = [run.urdf, "--motors", run.motors, *arm.joint_args()]
    run.run("excite", "excite", *robot, "--preset", "optimized", "--periods", str(periods), "--max-iter",
            str(max_iter), "--starts", "1", "--workers", "1", "-o", run.path("traj.csv"), "--json")
    run.run("record", "record", *robot, run.path("traj.csv"), "-o", run.path("train.mcap"), "-q", "--json")
    run.run("fit", "fit", *robot, run.path("train.mcap"), "-o", run.path("params.json"), "--workers", "1", "--json")
    bare = [run.urdf, *arm.joint_args()]
    log = [run.path("train.mcap"), "--params", run.path("params.json"), "--json"]
    run.run("replay", "replay", *bare, *log, "-o", run.path("replay.mcap"))
    run.run("report", "report", folder, "-o", run.path("report.html"), "--json")
    run.run("export_urdf", "export", run.path("params.json"), "--format", "urdf", "-o", run.path("identified.urdf"),
            "--json")
    run.run("export_mjcf", "export", run.path("params.json"), "--format", "mjcf", "-o", run.path("identified.xml"),
            "--json")
    run.run("check_urdf", "check", run.path("identified.urdf"), "--json")
    run.run("check_mjcf", "check", run.path("identified.xml"), "--json")
    run.run("replay_motors", "replay", *robot, *log)
    run.run("replay_nominal", "replay", *bare, *log, "--model", "nominal")
    run.run("replay_nominal_motors", "replay", *robot, *log, "--model", "nominal")
    return run
