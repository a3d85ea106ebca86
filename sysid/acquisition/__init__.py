"""Acquisition: the simulated robot, trajectories, and torque from motor current (eq. 6).

``sysid record ROBOT traj.csv -o run.mcap`` runs a trajectory on :class:`SimulatedRobot`, a
position-controlled "true" robot (parameters drawn near the nominal ones, physically
consistent) with EPOS4-like drivers, and streams the measured dataset to MCAP. The plant
steps one driver tick at a time, so closed-loop code (observer, admittance) can drive it.

Modules: :mod:`~sysid.acquisition.trajectory` and :mod:`~sysid.acquisition.trajectory_csv`
(the reference), :mod:`~sysid.acquisition.truth` (the true robot),
:mod:`~sysid.acquisition.controller` (position loop), :mod:`~sysid.acquisition.sensors`
(encoder, velocity, current; τ = N·K·I), :mod:`~sysid.acquisition.external` (injected τ_ext),
:mod:`~sysid.acquisition.plant` (the steppable plant), :mod:`~sysid.acquisition.simulate`
(the sample loop), :mod:`~sysid.acquisition.metadata` and :mod:`~sysid.acquisition.recorder`
(the dataset file).
"""

from __future__ import annotations

from sysid.acquisition.controller import ControllerGains, PositionController
from sysid.acquisition.external import ExternalTorque, TorqueEvent, TorqueTable, parse_tau_ext, read_tau_ext_csv
from sysid.acquisition.metadata import file_sha256, motor_metadata, sim_metadata
from sysid.acquisition.plant import Measurement, PlantConfig, SimulatedRobot, TickTruth
from sysid.acquisition.recorder import RecordSummary, record_sim
from sysid.acquisition.sensors import SensorModel, torque_from_current
from sysid.acquisition.simulate import (
    SimBlock,
    SimSettings,
    Simulation,
    check_trajectory,
    iter_simulation,
    make_plant,
    n_samples,
    simulate,
)
from sysid.acquisition.trajectory import Trajectory, sine_trajectory
from sysid.acquisition.trajectory_csv import match_robot, read_trajectory, write_trajectory
from sysid.acquisition.truth import (
    DEFAULT_TRUTH_SEED,
    TrueRobot,
    TruthPerturbation,
    draw_true_robot,
    physically_consistent,
    pseudo_inertia,
)

__all__ = [
    "DEFAULT_TRUTH_SEED", "ControllerGains", "ExternalTorque", "Measurement", "PlantConfig", "PositionController",
    "RecordSummary", "SensorModel", "SimBlock", "SimSettings", "SimulatedRobot", "Simulation", "TickTruth",
    "TorqueEvent", "TorqueTable", "Trajectory", "TrueRobot", "TruthPerturbation", "check_trajectory",
    "draw_true_robot", "file_sha256", "iter_simulation", "make_plant", "match_robot", "motor_metadata",
    "n_samples", "parse_tau_ext", "physically_consistent", "pseudo_inertia", "read_tau_ext_csv",
    "read_trajectory", "record_sim", "sim_metadata", "simulate", "sine_trajectory", "torque_from_current",
    "write_trajectory",
]
