"""Running a trajectory on the simulated robot: the sample loop behind ``sysid record``.

The drivers tick at ``driver_rate`` (1 kHz); every ``driver_rate / rate``-th tick is logged
(100 Hz by default, the paper's 10 ms). The reference at each tick is the trajectory's
quintic interpolation (:meth:`Trajectory.sample`), starting at the trajectory's first knot
with the robot at that pose and velocity (the drivers holding it, see
:meth:`SimulatedRobot.reset`). Run time starts at 0 at the first knot.

:func:`iter_simulation` yields blocks of logged samples (for streaming to a file);
:func:`simulate` collects them into a :class:`Simulation` with the dataset and the truth
that is not in it (true q, dq, ddq).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from sysid.acquisition.external import ExternalTorque
from sysid.acquisition.loads import draw_gain_factors, with_load
from sysid.acquisition.metadata import sim_metadata
from sysid.acquisition.plant import PlantConfig, SimulatedRobot
from sysid.model.trajectory import Trajectory
from sysid.model.trajectory_csv import match_robot
from sysid.model.trajectory_stream import TrajectoryStream
from sysid.acquisition.truth import DEFAULT_TRUTH_SEED, TruthPerturbation, draw_true_robot
from sysid.dataset import Dataset
from sysid.errors import InputError, LimitViolationError
from sysid.model.drives import torque_from_current
from sysid.model.payload import Payload
from sysid.model.robot import RobotSpec

__all__ = [
    "SimSettings", "SimBlock", "Simulation", "check_trajectory", "iter_simulation", "make_plant", "n_samples",
    "simulate",
]

_BLOCK_SAMPLES = 25  # logged samples per yielded block (0.25 s at 100 Hz)


@dataclass(frozen=True)
class SimSettings:
    """Everything that defines a simulated recording besides robot, trajectory and τ_ext.

    Attributes:
        rate: log rate [Hz], > 0, at most the driver rate and dividing it (100 Hz default).
        seed: measurement-noise seed (non-negative int).
        truth_seed: seed of the true robot (non-negative int; fixed default).
        perturbation: ranges of the true robot around the nominal one.
        plant: drivers, sensors and integrator.
        payload: a known load fixed to a link (:mod:`sysid.acquisition.loads`), or None.
        true_gains: spread of the true torque constants around the motors file's (0: exact,
            the default), drawn from ``truth_seed``.
    """

    rate: float = 100.0
    seed: int = 0
    truth_seed: int = DEFAULT_TRUTH_SEED
    perturbation: TruthPerturbation = field(default_factory=TruthPerturbation)
    plant: PlantConfig = field(default_factory=PlantConfig)
    payload: Payload | None = None
    true_gains: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.true_gains) and 0.0 <= self.true_gains <= 0.5):
            raise InputError(f"--true-gains: expected a fraction in [0, 0.5], got {self.true_gains!r}; use e.g. 0.15")
        top = self.plant.driver_rate
        ratio = top / self.rate if self.rate > 0 and math.isfinite(self.rate) else math.nan
        if not (math.isfinite(ratio) and ratio >= 1.0 - 1e-12 and abs(ratio - round(ratio)) < 1e-9):
            raise InputError(
                f"rate: expected 0 < rate <= {top:g} Hz dividing the driver rate {top:g} Hz, got {self.rate!r} Hz; "
                "use e.g. --rate 100 (or 125, 200, 500, 1000)"
            )
        for name in ("seed", "truth_seed"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
                raise InputError(f"{name}: expected a non-negative integer, got {value!r}")

    @property
    def ticks_per_sample(self) -> int:
        """Driver ticks between logged samples."""
        return int(round(self.plant.driver_rate / self.rate))

    @property
    def sample_time(self) -> float:
        """Log period [s]."""
        return self.ticks_per_sample / self.plant.driver_rate


@dataclass(frozen=True, eq=False)
class SimBlock:
    """Logged samples of one block; M samples, n joints, SI units.

    Attributes:
        t: (M,) run time [s].
        q, dq, current: (M, n) encoder position [rad], driver velocity [rad/s], current [A].
        tau: (M, n) N·K·I [N·m] (eq. 6, from the measured current).
        q_ref, dq_ref: (M, n) reference [rad, rad/s].
        tau_ext_true, tau_motor_true: (M, n) true external and motor torques [N·m].
        q_true, dq_true, ddq_true: (M, n) true state and ABA acceleration [rad, rad/s, rad/s²].
        saturated: (M, n) bool, motor torque at its limit.
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    current: np.ndarray
    tau: np.ndarray
    q_ref: np.ndarray
    dq_ref: np.ndarray
    tau_ext_true: np.ndarray
    tau_motor_true: np.ndarray
    q_true: np.ndarray
    dq_true: np.ndarray
    ddq_true: np.ndarray
    saturated: np.ndarray

    DATASET_CHANNELS: ClassVar[tuple[str, ...]] = (
        "q", "dq", "current", "tau", "q_ref", "dq_ref", "tau_ext_true", "tau_motor_true",
    )


def check_trajectory(trajectory: Trajectory | TrajectoryStream, robot: RobotSpec,
                     settings: SimSettings) -> Trajectory | TrajectoryStream:
    """Check a trajectory (in memory, or a file read block by block) against the robot and settings;
    return it in the robot's joint order.

    Raises:
        JointMismatchError: joints differ from the robot's identified joints.
        InputError: shorter than one log period.
        LimitViolationError: a position outside the joint range.
    """
    trajectory = match_robot(trajectory, robot)
    if trajectory.duration < settings.sample_time:
        raise InputError(
            f"{trajectory.source or 'trajectory'}: lasts {trajectory.duration:g} s, shorter than one log period "
            f"{settings.sample_time:g} s; give a longer trajectory or a higher --rate"
        )
    for block in trajectory.blocks():
        _check_positions(block, robot)
    return trajectory


def _check_positions(trajectory: Trajectory, robot: RobotSpec) -> None:
    """Raise LimitViolationError at the first knot outside a joint's range."""
    lim = robot.limit_arrays()
    tol = 1e-6  # rad: rounding of limits written in degrees
    low = trajectory.q < lim["lower"] - tol
    high = trajectory.q > lim["upper"] + tol
    if low.any() or high.any():
        row, col = np.argwhere(low | high)[0]
        raise LimitViolationError(
            f"{trajectory.source or 'trajectory'}: {robot.joints[col]} at "
            f"{math.degrees(trajectory.q[row, col]):.2f} deg "
            f"(t = {trajectory.t[row]:g} s) is outside its range [{math.degrees(lim['lower'][col]):.2f}, "
            f"{math.degrees(lim['upper'][col]):.2f}] deg; regenerate the trajectory within the limits"
        )


def make_plant(robot: RobotSpec, settings: SimSettings) -> SimulatedRobot:
    """The simulated robot the settings describe (true robot drawn from ``truth_seed``)."""
    truth = draw_true_robot(robot, settings.truth_seed, settings.perturbation)
    if settings.payload is not None or settings.true_gains > 0:
        gains = draw_gain_factors(robot, settings.truth_seed, settings.true_gains) if settings.true_gains > 0 else None
        truth = with_load(truth, settings.payload, gains)
    return SimulatedRobot(robot, truth, settings.plant, seed=settings.seed)


def n_samples(trajectory: Trajectory, settings: SimSettings) -> int:
    """Number of logged samples of a run: every log period within the trajectory's span."""
    return int(math.floor(trajectory.duration / settings.sample_time + 1e-9)) + 1


def iter_simulation(
    plant: SimulatedRobot,
    trajectory: Trajectory | TrajectoryStream,
    settings: SimSettings,
    tau_ext: ExternalTorque | None = None,
    *,
    block_samples: int = _BLOCK_SAMPLES,
) -> Iterator[SimBlock]:
    """Run the trajectory on the plant, yielding logged samples block by block.

    Args:
        plant: the simulated robot (reset here to the trajectory's start).
        trajectory: reference, in the robot's joint order (see :func:`check_trajectory`): in memory, or a
            file sampled block by block (:class:`sysid.model.trajectory_stream.TrajectoryStream`).
        settings: log rate and the rest.
        tau_ext: external torque, or None.
        block_samples: samples per block (>= 1).

    Yields:
        :class:`SimBlock` of up to ``block_samples`` samples, in time order.
    """
    m = settings.ticks_per_sample
    total = n_samples(trajectory, settings)
    t_start = trajectory.t0
    reference = trajectory.sampler()  # a file read block by block is sampled holding a few blocks
    q0, dq0, _ = reference.sample(np.array([t_start]))
    plant.reset(q0[0], dq0[0])
    n = plant.n
    last_tick = (total - 1) * m
    for first in range(0, total, block_samples):
        count = min(block_samples, total - first)
        # the block's samples and the ticks between them, up to the next block's first sample
        ticks = np.arange(first * m, min((first + count) * m, last_tick + 1))
        t_run = ticks / settings.plant.driver_rate
        q_ref, dq_ref, ddq_ref = reference.sample(t_start + t_run)
        ext = tau_ext.sample(t_run) if tau_ext is not None and not tau_ext.is_zero else np.zeros((ticks.size, n))
        out = {k: np.empty((count, n)) for k in ("q", "dq", "current", "q_true", "dq_true", "ddq_true",
                                                  "tau_motor_true", "tau_ext_true")}
        saturated = np.zeros((count, n), dtype=bool)
        step = plant.step
        for j in range(ticks.size):
            meas = step(q_ref[j], dq_ref[j], ddq_ref[j], ext[j])
            k, r = divmod(j, m)
            truth = plant.last
            saturated[k] |= truth.saturated
            if r == 0:
                out["q"][k], out["dq"][k], out["current"][k] = meas.q, meas.dq, meas.current
                out["q_true"][k], out["dq_true"][k], out["ddq_true"][k] = truth.q, truth.dq, truth.ddq
                out["tau_motor_true"][k], out["tau_ext_true"][k] = truth.tau_motor, truth.tau_ext
        yield SimBlock(
            t=t_run[::m], tau=torque_from_current(out["current"], plant.torque_per_amp), q_ref=q_ref[::m], dq_ref=dq_ref[::m],
            saturated=saturated, **out,
        )


@dataclass(frozen=True, eq=False)
class Simulation:
    """A whole simulated run in memory.

    Attributes:
        dataset: what ``sysid record`` writes (t, q, dq, current, tau, reference, truth torques).
        q_true, dq_true, ddq_true: (N, n) true state and acceleration [rad, rad/s, rad/s²]
            at the logged samples.
        saturated: (N, n) bool, motor torque at its limit during the sample's period.
        plant: the simulated robot after the run (truth, gains, substeps).
    """

    dataset: Dataset
    q_true: np.ndarray
    dq_true: np.ndarray
    ddq_true: np.ndarray
    saturated: np.ndarray
    plant: SimulatedRobot


def simulate(
    robot: RobotSpec,
    trajectory: Trajectory,
    settings: SimSettings | None = None,
    tau_ext: ExternalTorque | None = None,
    *,
    metadata: dict | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> Simulation:
    """Simulate a recording in memory (the library twin of ``sysid record``).

    Args:
        robot: the nominal robot.
        trajectory: the reference (any joint order; checked with :func:`check_trajectory`).
        settings: rate, seeds, perturbation, plant; defaults when None.
        tau_ext: external torque, or None.
        metadata: dataset metadata; None builds the standard one (:func:`sim_metadata`).
        progress: called with (samples done, total) after each block.

    Returns:
        The run: the dataset and the truth not stored in it.
    """
    settings = settings or SimSettings()
    trajectory = check_trajectory(trajectory, robot, settings)
    plant = make_plant(robot, settings)
    meta = metadata if metadata is not None else sim_metadata(robot, plant, settings, trajectory, tau_ext)
    blocks = []
    total = n_samples(trajectory, settings)
    for block in iter_simulation(plant, trajectory, settings, tau_ext):
        blocks.append(block)
        if progress is not None:
            progress(sum(b.t.size for b in blocks), total)
    cat = {name: np.concatenate([getattr(b, name) for b in blocks]) for name in
           ("t", *SimBlock.DATASET_CHANNELS, "q_true", "dq_true", "ddq_true", "saturated")}
    ds = Dataset(cat["t"], names=robot.joints, metadata=meta, **{c: cat[c] for c in SimBlock.DATASET_CHANNELS})
    return Simulation(ds, cat["q_true"], cat["dq_true"], cat["ddq_true"], cat["saturated"], plant)
