"""A params.json of vsa_torso fitted in seconds: synthetic torques of the simulation's true robot."""

from __future__ import annotations

from pathlib import Path

__all__ = ["fit_true_torso"]


def fit_true_torso(folder: Path, seconds: float = 30.0) -> Path:
    """Fit vsa_torso (all 8 joints) on τ = Y·φ_true + noise and write ``folder/params.json``.

    φ_true is the robot :class:`sysid.acquisition.SimulatedRobot` integrates by default (the
    default truth seed), so the result is what ``sysid fit`` of a recording would approach,
    without the simulation's cost.
    """
    from sysid.acquisition import draw_true_robot
    from sysid.dataset import write_dataset
    from sysid.estimation import FitSettings, identified_model, identify
    from sysid.model import load_robot

    from tests.helpers import synthetic_dataset

    robot = load_robot("vsa_torso")
    truth = draw_true_robot(robot)
    write_dataset(synthetic_dataset(robot, truth.parameters, seconds=seconds, seed=7), folder / "run.mcap")
    result, extra = identify(robot, [folder / "run.mcap"], [], FitSettings())
    return identified_model(result, extra).save(folder / "params.json")
