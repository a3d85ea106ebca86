"""Synthetic logs for the benchmarks, generated from the nominal model (no simulator).

The fit does not care where data comes from, so the benchmarks use the cheapest faithful
source: a seeded random Fourier excitation (:func:`sysid.excitation.random_series`, half of
every position, velocity and acceleration limit) evaluated in closed form, and the joint
torque of the *nominal* model on it — ``RNEA(q, q̇, q̈)`` with the armature, plus the nominal
viscous, Coulomb (smooth, ``coulomb_eps``) and offset friction, which is exactly
``Y(q, q̇, q̈)·φ_nominal + known torque`` of :class:`sysid.regressor.Regressor`. Gaussian noise
is added to the measured positions, velocities and currents (the torque is ``N·K·I``).

:func:`write_synthetic_log` streams a log of any length through a
:class:`sysid.dataset.DatasetWriter` block by block, so generating one hour at 1 kHz keeps the
generator's own memory at one block.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from sysid.dataset import Dataset, DatasetWriter
from sysid.errors import InputError
from sysid.model.drives import current_from_torque, torque_from_current
from sysid.model.robot import RobotSpec
from sysid.regressor.friction import DEFAULT_COULOMB_EPS, DEFAULT_TERMS, FRICTION_TERMS, FrictionLaw

__all__ = ["SyntheticLog", "iter_synthetic_blocks", "synthetic_dataset", "write_synthetic_log"]


@dataclass(frozen=True)
class SyntheticLog:
    """How a synthetic log is made.

    Attributes:
        duration_s: log length [s] (> 0).
        rate_hz: sample rate [Hz] (> 0).
        seed: seed of the excitation and of the noise.
        q_noise: standard deviation of the position noise [rad].
        dq_noise: standard deviation of the velocity noise [rad/s].
        current_noise: standard deviation of the current noise [A].
        block_s: seconds of samples generated (and written) at a time (> 0).
    """

    duration_s: float
    rate_hz: float = 1000.0
    seed: int = 0
    q_noise: float = 1e-5
    dq_noise: float = 1e-3
    current_noise: float = 0.01
    block_s: float = 10.0

    def __post_init__(self) -> None:
        for name in ("duration_s", "rate_hz", "block_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InputError(f"synthetic log {name} must be > 0, got {value!r}")
        for name in ("q_noise", "dq_noise", "current_noise"):
            if not (getattr(self, name) >= 0):
                raise InputError(f"synthetic log {name} must be >= 0, got {getattr(self, name)!r}")

    @property
    def n_samples(self) -> int:
        """Number of samples of the log."""
        return max(2, int(round(self.duration_s * self.rate_hz)))


def _nominal_torque(robot: RobotSpec, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
    """Nominal joint torque [N·m] (M, n): RNEA with armature plus nominal friction."""
    model = robot.model
    data = model.createData()
    tau = np.empty_like(q)
    for k in range(q.shape[0]):
        tau[k] = pin.rnea(model, data, q[k], dq[k], ddq[k])
    law = FrictionLaw({t.name: np.array([t.nominal(f, 0.0) for f in robot.friction]) for t in FRICTION_TERMS
                       if t.name in DEFAULT_TERMS + ("fo",)}, DEFAULT_COULOMB_EPS)
    return tau + law.torque(dq)


def iter_synthetic_blocks(robot: RobotSpec, log: SyntheticLog) -> Iterator[Dataset]:
    """The log as consecutive :class:`Dataset` blocks of ``log.block_s`` seconds.

    Yields:
        Datasets with t (M,) [s], q (M, n) [rad], dq [rad/s], current [A], tau = N·K·I [N·m]
        in the robot's joint order; concatenated they are the whole log.
    """
    from sysid.excitation import random_series

    series = random_series(robot, seed=log.seed)
    rng = np.random.default_rng(log.seed + 1)
    per_amp = robot.torque_per_amp()
    metadata = {"robot": robot.name, "source": "synthetic (nominal model + noise, sysid.bench)",
                "sample_time": 1.0 / log.rate_hz, "seed": log.seed}
    total = log.n_samples
    step = max(1, int(round(log.block_s * log.rate_hz)))
    for start in range(0, total, step):
        t = np.arange(start, min(start + step, total)) / log.rate_hz
        q, dq, ddq = series.evaluate(t)
        tau = _nominal_torque(robot, q, dq, ddq)
        current = current_from_torque(tau, per_amp)
        if log.current_noise:
            current = current + rng.normal(0.0, log.current_noise, tau.shape)
        yield Dataset(t=t, q=q + rng.normal(0.0, log.q_noise, q.shape), dq=dq + rng.normal(0.0, log.dq_noise, dq.shape),
                      current=current, tau=torque_from_current(current, per_amp), names=robot.joints, metadata=metadata)


def synthetic_dataset(robot: RobotSpec, log: SyntheticLog) -> Dataset:
    """The whole synthetic log in memory (for short logs)."""
    blocks = list(iter_synthetic_blocks(robot, log))
    first = blocks[0]
    return Dataset(t=np.concatenate([b.t for b in blocks]), q=np.concatenate([b.q for b in blocks]),
                   dq=np.concatenate([b.dq for b in blocks]), current=np.concatenate([b.current for b in blocks]),
                   tau=np.concatenate([b.tau for b in blocks]), names=first.names, metadata=first.metadata)


def write_synthetic_log(robot: RobotSpec, log: SyntheticLog, path: str | Path) -> Path:
    """Stream the synthetic log into a dataset MCAP file, one block at a time.

    Returns:
        The written file.
    """
    path = Path(path)
    blocks = iter_synthetic_blocks(robot, log)
    first = next(blocks)
    with DatasetWriter(path, robot.joints, first.metadata) as writer:
        writer.append(first.t, first.q, first.dq, first.current, first.tau)
        for block in blocks:
            writer.append(block.t, block.q, block.dq, block.current, block.tau)
    return path
