"""The ``sysid`` metadata record of a simulated dataset.

DESIGN.md asks for: schema version (added by the dataset writer), robot, joints, motor
spec, sample time, source, seed and noise model. A simulated run adds what a later fit or
observer test needs to compare against: the true parameters (standard vector with the
Regressor's names, beside the nominal one), the truth seed and perturbation ranges, the
drivers' gains, the integrator, the external torque and the torque noise floor
``N·K·σ_eff`` per joint. Keys (all SI)::

    source: "sim"                      sysid_version, backend: "sysid.acquisition.sim"
    robot, robot_source, joints, locked_joints_rad
    motors: {joint: {gear_ratio, torque_constant_NmA, torque_per_amp_NmA, rotor_inertia_kgm2,
                     armature_kgm2, current_limit_A}}
    rate_hz, sample_time_s, seed, truth_seed
    noise: {current_noise_std_A, current_resolution_A, current_std_effective_A,
            encoder_counts_per_motor_turn, encoder_resolution_rad, torque_noise_floor_Nm, ...}
    torque_noise_floor_Nm: [per joint]  tau: "N*K*I (eq. 6)..."   sign_convention
    sim: {driver_rate_hz, controller, torque_limit_Nm, integrator, friction_model, coulomb_eps_rad_s}
    truth: {seed, perturbation, parameters: {names, values, nominal}, friction_offset, armature}
    trajectory: {source, sha256, t0_s, duration_s, knots}
    tau_ext: [{kind, joint, amplitude_Nm, t0_s, width_s} | {kind: file, path, ...}]

Nothing here depends on wall-clock time, so the same inputs and seeds give the same file.
"""

from __future__ import annotations

import hashlib
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

from sysid import __version__

if TYPE_CHECKING:  # types only: the importers use this module without the simulator
    from sysid.acquisition.external import ExternalTorque
    from sysid.acquisition.plant import SimulatedRobot
    from sysid.acquisition.simulate import SimSettings
    from sysid.model.robot import RobotSpec
    from sysid.model.trajectory import Trajectory

__all__ = ["SIGN_CONVENTION", "file_sha256", "metadata_header", "motor_metadata", "sim_metadata"]


def file_sha256(path: str | Path) -> str | None:
    """sha256 hex digest of a file, or None when it is not a readable file."""
    path = Path(path)
    try:
        with open(path, "rb") as stream:
            return hashlib.file_digest(stream, "sha256").hexdigest()
    except OSError:
        return None


def _trajectory_sha256(trajectory: Trajectory) -> str:
    """sha256 of the trajectory's source file, or of its canonical CSV text when it has none."""
    digest = file_sha256(trajectory.source) if trajectory.source else None
    if digest is None:
        from sysid.model.trajectory_csv import trajectory_csv_text

        digest = hashlib.sha256(trajectory_csv_text(trajectory).encode("utf-8")).hexdigest()
    return digest


def motor_metadata(robot: RobotSpec) -> dict[str, dict[str, Any]]:
    """Motor spec of each identified joint (None values for an unlimited current)."""
    out = {}
    for joint, motor in zip(robot.joints, robot.motors):
        if motor is None:
            out[joint] = None
            continue
        out[joint] = {
            "gear_ratio": motor.gear_ratio,
            "torque_constant_NmA": motor.torque_constant,
            "torque_per_amp_NmA": motor.torque_per_amp,
            "rotor_inertia_kgm2": motor.rotor_inertia,
            "armature_kgm2": motor.armature,
            "current_limit_A": motor.current_limit if math.isfinite(motor.current_limit) else None,
        }
    return out


SIGN_CONVENTION = "M(q) ddq + C(q, dq) dq + G(q) + tau_f = tau_motor + tau_ext"


def metadata_header(robot: RobotSpec, source: str, backend: str, rate_hz: float, sample_time_s: float) -> dict[str, Any]:
    """The entries every dataset's metadata starts with, recorded or imported.

    Args:
        robot: the robot the data belongs to.
        source: ``sim`` or ``import``.
        backend: the module that produced the data.
        rate_hz, sample_time_s: the log's rate [Hz] and sample time [s].
    """
    return {
        "source": source,
        "backend": backend,
        "sysid_version": __version__,
        "robot": robot.name,
        "robot_source": robot.source,
        "joints": list(robot.joints),
        "locked_joints_rad": dict(robot.locked),
        "motors": motor_metadata(robot),
        "rate_hz": rate_hz,
        "sample_time_s": sample_time_s,
        "sign_convention": SIGN_CONVENTION,
    }


def sim_metadata(
    robot: RobotSpec,
    plant: SimulatedRobot,
    settings: SimSettings,
    trajectory: Trajectory,
    tau_ext: ExternalTorque | None = None,
) -> dict[str, Any]:
    """The metadata dict of a simulated recording (see module docstring).

    Args:
        robot: the nominal robot.
        plant: the simulated robot (truth, gains, integrator).
        settings: rate, seeds, perturbation.
        trajectory: the reference; its source file is hashed when it exists, else (a design
            handed over in memory) the CSV text sysid would write for it, so a recording from
            memory and one from the ``traj.csv`` written for the same design carry the same hash.
        tau_ext: external torque, or None.
    """
    sensors = plant.config.sensors
    floor = sensors.torque_noise_floor(plant.torque_per_amp)
    return {
        **metadata_header(robot, "sim", "sysid.acquisition.sim", settings.rate, settings.sample_time),
        "seed": settings.seed,
        "truth_seed": settings.truth_seed,
        "noise": {**sensors.as_dict(robot), "current_lag_delay_s": sensors.current_lag_delay(plant.dt)},
        "torque_noise_floor_Nm": floor.tolist(),
        "tau": "N*K*I (eq. 6) from the measured (noisy, rounded) current",
        "sim": {k: v for k, v in plant.describe().items() if k != "sensors"},
        "truth": plant.truth.metadata(),
        "trajectory": {
            "source": trajectory.source,
            "sha256": _trajectory_sha256(trajectory),
            "t0_s": trajectory.t0,
            "duration_s": trajectory.duration,
            "knots": int(trajectory.n_samples),
        },
        "tau_ext": [] if tau_ext is None else tau_ext.describe(),
    }
