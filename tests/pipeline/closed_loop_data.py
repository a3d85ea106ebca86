"""Closed-loop recordings of ever6 for the IDIM-IV / DIDIM tests, small enough for the default suite.

The closed-loop methods need a run made by a controller tracking a reference: the open-loop
``tests.helpers.synthetic_dataset`` (torque computed from a given motion) has none, so the data
come from the built-in simulator (:func:`sysid.acquisition.simulate.simulate`), whose true robot
is drawn physically consistent (:func:`sysid.acquisition.truth.draw_true_robot`) and whose
metadata states the drives' gains and the truth. The reference is ``tests.helpers.smooth_motion``
(a sum of sines), 8 s at 100 Hz, drives at 200 Hz (one fifth of the default ticks: the replay
of each iterate costs ~0.2 s).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tests.helpers import smooth_motion

__all__ = ["DRIVER_RATE", "record", "truth_of"]

DRIVER_RATE = 200.0


def record(robot, path: Path, *, seconds: float = 8.0, seed: int = 0, encoder_counts: int = 0,
           current_noise: float = 0.0, motion_seed: int = 5) -> Path:
    """Simulate a closed-loop run and write it to ``path`` (MCAP). Noise-free with the defaults."""
    from sysid.acquisition.plant import PlantConfig
    from sysid.acquisition.sensors import SensorModel
    from sysid.acquisition.simulate import SimSettings, simulate
    from sysid.dataset import write_dataset
    from sysid.model.trajectory import Trajectory

    t, q, dq, ddq = smooth_motion(robot, seconds, 0.01, motion_seed)
    reference = Trajectory(t=t, q=q, dq=dq, ddq=ddq, joints=tuple(robot.joints), source="smooth_motion")
    sensors = SensorModel(current_noise=current_noise, current_resolution=0.0, encoder_counts=encoder_counts)
    settings = SimSettings(rate=100.0, seed=seed, plant=PlantConfig(driver_rate=DRIVER_RATE, sensors=sensors))
    write_dataset(simulate(robot, reference, settings).dataset, path)
    return path


def truth_of(path: Path, names: tuple[str, ...]) -> np.ndarray:
    """The true standard parameters of a simulated recording, in the order of ``names``."""
    from sysid.dataset import read_dataset

    truth = read_dataset(path).metadata["truth"]["parameters"]
    return np.array([truth["values"][truth["names"].index(n)] for n in names])
