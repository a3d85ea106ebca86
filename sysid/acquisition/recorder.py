"""``sysid record`` with the simulated backend: run a trajectory, stream the dataset to MCAP.

The reference may be a ``traj.csv`` path or a design held in memory (a
:class:`~sysid.model.trajectory.Trajectory` or an excitation design that carries one), so
a notebook or the demo hands ``excite``'s result straight to :func:`record_sim`.

:func:`record_sim` checks every input first (trajectory against the robot, rate, seeds,
external torque, output path), so a bad input leaves no file behind. It then opens a
:class:`~sysid.dataset.DatasetWriter` (``NAME.partial``, renamed to ``NAME`` at the end)
and appends each simulated block as it comes: a killed recording leaves a readable
``NAME.partial`` holding all but the last flush period (0.25 s of log time).
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sysid.acquisition.external import ExternalTorque
from sysid.acquisition.metadata import sim_metadata
from sysid.acquisition.simulate import SimSettings, check_trajectory, iter_simulation, make_plant, n_samples
from sysid.model.trajectory import Trajectory, TrajectoryLike, as_trajectory
from sysid.dataset import DatasetWriter
from sysid.errors import DatasetError, InputError, OutputPathError
from sysid.model.motion_limits import motion_violations
from sysid.model.robot import RobotSpec

__all__ = ["RecordSummary", "record_sim"]


@dataclass(frozen=True, eq=False)
class RecordSummary:
    """What a recording produced.

    Attributes:
        path: the dataset file written.
        joints: n joint names.
        n_samples: logged samples N.
        rate: log rate [Hz].
        duration: simulated time [s].
        wall_time: wall-clock time of the simulation and writing [s].
        max_tracking_error: (n,) max |q_ref - q_true| over the logged samples [rad].
        saturated_fraction: (n,) fraction of logged periods with the motor torque at its limit.
        torque_noise_floor: (n,) N·K·σ_eff [N·m].
        seed: noise seed. truth_seed: truth seed.
        limit_violations: one line per joint whose measured motion left its limits
            (:func:`sysid.model.motion_limits.motion_violations`); empty for a good run.
        faults: the simulated sensor faults in words (current lag, coloured noise); empty for none.
    """

    path: Path
    joints: tuple[str, ...]
    n_samples: int
    rate: float
    duration: float
    wall_time: float
    max_tracking_error: np.ndarray
    saturated_fraction: np.ndarray
    torque_noise_floor: np.ndarray
    seed: int
    truth_seed: int
    limit_violations: tuple[str, ...] = ()
    faults: str = ""

    def __post_init__(self) -> None:
        if self.n_samples < 1 or not self.rate > 0:
            raise InputError(f"record summary: expected samples >= 1 and rate > 0, got {self.n_samples}, {self.rate}")

    @property
    def realtime_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        return self.duration / self.wall_time if self.wall_time > 0 else math.inf

    def as_dict(self) -> dict:
        """JSON-friendly form (the ``--json`` output of ``sysid record``)."""
        return {
            "output": str(self.path),
            "source": "sim",
            "joints": list(self.joints),
            "n_samples": self.n_samples,
            "rate_hz": self.rate,
            "duration_s": self.duration,
            "wall_time_s": self.wall_time,
            "realtime_factor": self.realtime_factor,
            "seed": self.seed,
            "truth_seed": self.truth_seed,
            "max_tracking_error_deg": dict(zip(self.joints, np.degrees(self.max_tracking_error).tolist())),
            "saturated_fraction": dict(zip(self.joints, self.saturated_fraction.tolist())),
            "torque_noise_floor_Nm": dict(zip(self.joints, self.torque_noise_floor.tolist())),
            "limit_violations": list(self.limit_violations),
            "within_limits": not self.limit_violations,
            "faults": self.faults,
        }

    def text(self) -> str:
        """Human summary, a few lines."""
        worst = int(np.argmax(self.max_tracking_error))
        lines = [
            f"wrote {self.path}: {self.n_samples} samples at {self.rate:g} Hz, {self.duration:.2f} s, "
            f"{len(self.joints)} joints (simulated robot, seed {self.seed}, truth seed {self.truth_seed})",
            f"simulation: {self.wall_time:.2f} s wall, {self.realtime_factor:.1f}x real time; max tracking error "
            f"{math.degrees(self.max_tracking_error[worst]):.3f} deg ({self.joints[worst]})",
            "torque noise floor N·K·σ [N·m]: "
            + ", ".join(f"{j} {v:.3f}" for j, v in zip(self.joints, self.torque_noise_floor)),
        ]
        if self.faults:
            lines.append(f"simulated faults: {self.faults}")
        if self.limit_violations:
            lines.append("outside the limits: " + "; ".join(self.limit_violations))
        sat = self.saturated_fraction
        if sat.any():
            lines.append("saturated: " + ", ".join(f"{j} {100 * v:.1f}%" for j, v in zip(self.joints, sat) if v > 0))
        return "\n".join(lines)


def _check_output(output: Path, trajectory: Trajectory, tau_ext: ExternalTorque | None) -> None:
    if output.suffix != ".mcap":
        raise OutputPathError(f"-o {output}: a dataset is an .mcap file; name the output e.g. run.mcap")
    if not output.parent.is_dir():
        raise OutputPathError(f"-o {output}: directory {output.parent} does not exist; create it first")
    inputs = [trajectory.source] + ([tab.source for tab in tau_ext.tables] if tau_ext else [])
    if output.exists():
        for src in inputs:
            if src and Path(src).exists() and os.path.samefile(src, output):
                raise OutputPathError(f"-o {output}: is an input file; inputs are never overwritten, choose another name")


def _check_finite(block, output: Path, writer, done: int) -> None:
    """Refuse a block whose simulated state is not finite: the simulation diverged (a load the
    robot cannot carry), which is not a damaged log to repair.

    Raises:
        DatasetError: naming the time, and what is kept (the samples before it) or not.
    """
    arrays = (block.q, block.dq, block.current, block.tau)
    if all(np.isfinite(a).all() for a in arrays):
        return
    row = min(int(np.argmin(np.isfinite(a).all(axis=1))) for a in arrays if not np.isfinite(a).all())
    kept = (f"the {done} samples before it are in {writer.partial_path} (save them with: sysid recover "
            f"{writer.partial_path} -o {output})" if done else "nothing was written")
    raise DatasetError(f"-o {output}: the simulation diverged at t = {float(block.t[row]):.3f} s (non-finite joint "
                       f"state: a --tau-ext, --payload or gain the robot cannot follow); lower it; {kept}")


def record_sim(
    robot: RobotSpec,
    trajectory: TrajectoryLike,
    output: str | os.PathLike[str],
    settings: SimSettings | None = None,
    tau_ext: ExternalTorque | None = None,
    *,
    progress: Callable[[int, int], None] | None = None,
    environment: str | os.PathLike[str] | None = None,
    collision: str | os.PathLike[str] | None = None,
    package_dirs: tuple[str | os.PathLike[str], ...] = (),
) -> RecordSummary:
    """Record a trajectory on the simulated robot into a dataset MCAP file.

    Args:
        robot: the nominal robot (the true one is drawn from ``settings.truth_seed``).
        trajectory: the reference (checked against the robot first): a
            :class:`~sysid.model.trajectory.Trajectory`, a design made in memory that holds one
            (``sysid.excitation.excite``'s result) or the path of a ``traj.csv``.
        output: the ``.mcap`` file to write (replaced if it exists).
        settings: rate, seeds, perturbation and plant; defaults when None.
        tau_ext: external torque to inject, or None.
        progress: called with (samples written, total) after each block.
        environment: an ``env.yaml`` of world shapes the links must not touch (the robot's own
            collision shapes are always checked, :mod:`sysid.collision`).
        collision: a collision YAML replacing or extending the robot's shapes (``--collision``).
        package_dirs: folders holding the packages of ``package://`` mesh URIs (``--package-dir``).

    Returns:
        The summary of the run.

    Raises:
        InputError, JointMismatchError, LimitViolationError: a bad input (nothing written).
    """
    settings = settings or SimSettings()
    output = Path(output)
    if isinstance(trajectory, (str, os.PathLike)):  # a file: read block by block, never held whole
        from sysid.model.trajectory_stream import scan_trajectory

        trajectory = check_trajectory(scan_trajectory(trajectory), robot, settings)
    else:
        trajectory = check_trajectory(as_trajectory(trajectory), robot, settings)
    blocks = ((b.t, b.q, b.dq, b.ddq) for b in trajectory.blocks())
    _check_output(output, trajectory, tau_ext)
    from sysid.collision.refusal import refuse_collisions_in_blocks  # the links must not hit each other

    refuse_collisions_in_blocks(robot, blocks, f"{trajectory.source or 'trajectory'}",
                                "regenerate it with `sysid excite` (it checks clearance)", environment, collision,
                                package_dirs)
    plant = make_plant(robot, settings)
    meta = sim_metadata(robot, plant, settings, trajectory, tau_ext)
    total = n_samples(trajectory, settings)
    n = robot.dof
    max_err = np.zeros(n)
    q_min, q_max, speed = np.full(n, np.inf), np.full(n, -np.inf), np.zeros(n)
    sat_count = np.zeros(n)
    done = 0
    start = time.perf_counter()
    with DatasetWriter(output, robot.joints, meta) as writer:
        for block in iter_simulation(plant, trajectory, settings, tau_ext):
            _check_finite(block, output, writer, done)
            writer.append(block.t, block.q, block.dq, block.current, block.tau, q_ref=block.q_ref,
                          dq_ref=block.dq_ref, tau_ext_true=block.tau_ext_true, tau_motor_true=block.tau_motor_true)
            max_err = np.maximum(max_err, np.abs(block.q_ref - block.q_true).max(axis=0))
            sat_count += block.saturated.sum(axis=0)
            q_min = np.fmin(q_min, np.min(block.q, axis=0, initial=np.inf))  # NaN only where every sample is
            q_max = np.fmax(q_max, np.max(block.q, axis=0, initial=-np.inf))
            speed = np.fmax(speed, np.max(np.abs(block.dq), axis=0, initial=0.0))
            done += block.t.size
            if progress is not None:
                progress(done, total)
    wall = time.perf_counter() - start
    return RecordSummary(
        path=output, joints=robot.joints, n_samples=done, rate=settings.rate,
        duration=(done - 1) * settings.sample_time, wall_time=wall, max_tracking_error=max_err,
        saturated_fraction=sat_count / done,
        torque_noise_floor=plant.config.sensors.torque_noise_floor(plant.torque_per_amp),
        seed=settings.seed, truth_seed=settings.truth_seed,
        limit_violations=tuple(motion_violations(robot.joints, robot.limits, q_min, q_max, speed)),
        faults=_faults(plant),
    )


def _faults(plant) -> str:
    """The plant's simulated sensor faults in words ("" for none)."""
    sensors, out = plant.config.sensors, []
    if sensors.current_lag_s > 0:
        cutoff, delay = 1 / (2 * math.pi * sensors.current_lag_s), sensors.current_lag_delay(plant.dt)
        out.append(f"current lag time constant {1e3 * sensors.current_lag_s:g} ms (cut-off {cutoff:.3g} Hz, delay "
                   f"{1e3 * delay:.3f} ms)")
    if sensors.noise_color > 0:
        out.append(f"AR(1) current noise, coefficient {sensors.noise_color:g} per driver tick")
    return "; ".join(out)
