"""Acquisition: the simulated robot, trajectories, and torque from motor current (eq. 6).

``sysid record ROBOT traj.csv -o run.mcap`` runs a trajectory on :class:`SimulatedRobot`, a
position-controlled "true" robot (parameters drawn near the nominal ones, physically
consistent) with EPOS4-like drivers, and streams the measured dataset to MCAP. The plant
steps one driver tick at a time, so closed-loop code (observer, admittance) can drive it.

The reference is a :class:`~sysid.model.trajectory.Trajectory` (re-exported here with its
CSV reader and writer from :mod:`sysid.model.trajectory_csv`). Modules:
:mod:`~sysid.acquisition.trajectory` (a smooth test trajectory), :mod:`~sysid.acquisition.truth` (the true robot),
:mod:`~sysid.acquisition.controller` (position loop), :mod:`~sysid.acquisition.sensors`
(encoder, velocity, current; τ = N·K·I), :mod:`~sysid.acquisition.external` (injected τ_ext),
:mod:`~sysid.acquisition.plant` (the steppable plant), :mod:`~sysid.acquisition.simulate`
(the sample loop), :mod:`~sysid.acquisition.metadata` and :mod:`~sysid.acquisition.recorder`
(the dataset file).
"""

from __future__ import annotations

from sysid.lazy import lazy_exports

# Loaded on first use (PEP 562): importing one acquisition module (the CSV importer, say) does not
# pull in the simulator and, through it, the estimation stack and scipy.signal.
_EXPORTS: dict[str, str] = {
    "ControllerGains": "sysid.acquisition.controller",
    "DEFAULT_TRUTH_SEED": "sysid.acquisition.truth",
    "ExternalTorque": "sysid.acquisition.external",
    "Measurement": "sysid.acquisition.plant",
    "PlantConfig": "sysid.acquisition.plant",
    "PositionController": "sysid.acquisition.controller",
    "RecordSummary": "sysid.acquisition.recorder",
    "SensorModel": "sysid.acquisition.sensors",
    "SimBlock": "sysid.acquisition.simulate",
    "SimSettings": "sysid.acquisition.simulate",
    "SimulatedRobot": "sysid.acquisition.plant",
    "Simulation": "sysid.acquisition.simulate",
    "TickTruth": "sysid.acquisition.plant",
    "TorqueEvent": "sysid.acquisition.external",
    "TorqueTable": "sysid.acquisition.external",
    "Trajectory": "sysid.model.trajectory",
    "TrueRobot": "sysid.acquisition.truth",
    "TruthPerturbation": "sysid.acquisition.truth",
    "check_trajectory": "sysid.acquisition.simulate",
    "draw_true_robot": "sysid.acquisition.truth",
    "file_sha256": "sysid.acquisition.metadata",
    "iter_simulation": "sysid.acquisition.simulate",
    "make_plant": "sysid.acquisition.simulate",
    "match_robot": "sysid.model.trajectory_csv",
    "motor_metadata": "sysid.acquisition.metadata",
    "n_samples": "sysid.acquisition.simulate",
    "parse_tau_ext": "sysid.acquisition.external",
    "physically_consistent": "sysid.acquisition.truth",
    "read_tau_ext_csv": "sysid.acquisition.external",
    "read_trajectory": "sysid.model.trajectory_csv",
    "record_sim": "sysid.acquisition.recorder",
    "sim_metadata": "sysid.acquisition.metadata",
    "simulate": "sysid.acquisition.simulate",
    "sine_trajectory": "sysid.acquisition.trajectory",
    "write_trajectory": "sysid.model.trajectory_csv",
}

__all__ = [
    "DEFAULT_TRUTH_SEED", "ControllerGains", "ExternalTorque", "Measurement", "PlantConfig", "PositionController",
    "RecordSummary", "SensorModel", "SimBlock", "SimSettings", "SimulatedRobot", "Simulation", "TickTruth",
    "TorqueEvent", "TorqueTable", "Trajectory", "TrueRobot", "TruthPerturbation", "check_trajectory",
    "draw_true_robot", "file_sha256", "iter_simulation", "make_plant", "match_robot", "motor_metadata",
    "n_samples", "parse_tau_ext", "physically_consistent", "read_tau_ext_csv",
    "read_trajectory", "record_sim", "sim_metadata", "simulate", "sine_trajectory",
    "write_trajectory",
]


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
