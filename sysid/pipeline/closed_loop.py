"""A recorded run replayed in closed loop on a candidate model: what IDIM-IV and DIDIM simulate.

Both methods need the run the robot *would* have made with parameters φ: the same controller
tracking the same reference, from the same start. This module builds that simulation from the
built-in simulator (:class:`sysid.acquisition.plant.SimulatedRobot`, whose drives are the
loop ``sysid record`` runs) with φ as the true robot and noise-free sensors:

* **Recorded controller.** A recording made by ``sysid record`` states its drives' gains
  (``sim.controller``: kp, ki, kd, velocity and acceleration feed-forward, the derivative
  filter), the driver rate and the encoder resolution in its metadata, and holds the
  reference on ``/reference`` (q_ref, dq_ref; ddq_ref is their central difference). The
  replay uses all of them: with the true parameters it reproduces the recording's motion.
* **Given controller** (``--controller-gains``), for logs that state none (imported logs):
  ``KP,KD`` for every joint or ``JOINT=KP,KD;...`` (a PD, joint-torque units N·m/rad and
  N·m·s/rad), or ``bandwidth=HZ`` (the built-in drives' PID with feed-forward, tuned on the
  nominal model for that bandwidth). Without a recorded reference the loop tracks the
  recorded positions, low-passed like the fit's (and their derivatives). A loop the robot did
  not run gives states close to the recorded ones when it is stiff (useful as instruments),
  but its torque is not the robot's: DIDIM's output error is then a statement about the
  assumed loop, not about the robot.

The model: each link's ten standard parameters of φ (physically consistent links; one on the
boundary of the cone is moved just inside, :func:`sysid.estimation.consistency.nearest_consistent`),
the regressor's friction terms with φ's values, the known armature plus a fitted ``Ia``, the
fitted offset ``fo`` (none when not fitted). A joint without a motor gets a unit drive (the replay
commands joint torques; a motor only converts and limits them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from sysid.acquisition.controller import ControllerGains
from sysid.acquisition.plant import PlantConfig, SimulatedRobot
from sysid.acquisition.sensors import SensorModel
from sysid.acquisition.simulate import SimSettings, iter_simulation
from sysid.acquisition.truth import TrueRobot, physically_consistent
from sysid.errors import InputError, SolverError
from sysid.model.drives import MotorSpec
from sysid.model.robot import RobotSpec
from sysid.model.trajectory import Trajectory
from sysid.regressor.friction import TERM_BY_NAME, FrictionModel
from sysid.regressor.regressor import Regressor

__all__ = ["LoopSpec", "loop_of", "model_of", "parse_controller_gains", "simulate_run"]

_DRIVER_RATE = 1000.0  # Hz: the loop rate of a given controller when the log is slower


@dataclass(frozen=True, eq=False)
class LoopSpec:
    """The closed loop a run is replayed with.

    Attributes:
        gains: the drives' gains, or None for the built-in PID tuned at ``bandwidth_hz``.
        bandwidth_hz: tuning bandwidth [Hz] when ``gains`` is None.
        driver_rate: loop rate [Hz], a multiple of the log rate.
        encoder_counts: encoder counts per motor turn (0: exact positions).
        source: ``"recorded"`` (the metadata's drives) or ``"given"`` (``--controller-gains``).
    """

    gains: ControllerGains | None
    bandwidth_hz: float
    driver_rate: float
    encoder_counts: int
    source: str

    def __post_init__(self) -> None:
        if self.source not in ("recorded", "given"):
            raise InputError(f"closed loop source: expected recorded or given, got {self.source!r}")
        if not (math.isfinite(self.driver_rate) and 100.0 <= self.driver_rate <= 20000.0):
            raise InputError(f"closed loop: driver rate {self.driver_rate!r} Hz outside 100..20000 Hz")

    def describe(self, joints: tuple[str, ...]) -> dict:
        """JSON-friendly form for params.json."""
        law = (self.gains.as_dict(joints) if self.gains is not None
               else {"law": "built-in drives' PID with feed-forward, tuned on the nominal model",
                     "bandwidth_hz": self.bandwidth_hz})
        return {"source": self.source, "driver_rate_hz": self.driver_rate, "encoder_counts": self.encoder_counts,
                "controller": law}


def parse_controller_gains(text: str, joints: tuple[str, ...]) -> ControllerGains | float:
    """``--controller-gains``: ``KP,KD`` (every joint), ``JOINT=KP,KD;JOINT=KP,KD`` (every joint
    named) or ``bandwidth=HZ``; returns the PD's gains, or the bandwidth [Hz].

    Raises:
        InputError: any other form, a missing or unknown joint, or a negative gain.
    """
    text = text.strip()
    example = "e.g. --controller-gains 400,20 (kp N·m/rad, kd N·m·s/rad) or --controller-gains bandwidth=10"
    if text.startswith("bandwidth="):
        try:
            hz = float(text.partition("=")[2])
        except ValueError:
            raise InputError(f"--controller-gains {text!r}: bandwidth=HZ needs a number; {example}") from None
        if not (math.isfinite(hz) and 0.0 < hz <= 50.0):
            raise InputError(f"--controller-gains {text!r}: expected a bandwidth in (0, 50] Hz; {example}")
        return hz

    def pair(item: str) -> tuple[float, float]:
        try:
            kp, kd = (float(v) for v in item.split(","))
        except ValueError:
            raise InputError(f"--controller-gains {text!r}: expected KP,KD; {example}") from None
        return kp, kd

    if "=" not in text:
        kp, kd = pair(text)
        values = {j: (kp, kd) for j in joints}
    else:
        values = {}
        for item in text.split(";"):
            joint, _, gains = item.partition("=")
            if joint.strip() not in joints:
                raise InputError(f"--controller-gains: {joint.strip()!r} is not an identified joint; joints are "
                                 f"{list(joints)}")
            values[joint.strip()] = pair(gains)
        missing = [j for j in joints if j not in values]
        if missing:
            raise InputError(f"--controller-gains: no gains for {missing}; give every joint, or KP,KD for all")
    kp = np.array([values[j][0] for j in joints])
    kd = np.array([values[j][1] for j in joints])
    zero = np.zeros(len(joints))
    return ControllerGains(kp=kp, ki=zero, kd=kd, kff_vel=zero, kff_acc=zero, derivative_filter_hz=None)


def loop_of(metadata: dict, dt: float, given: ControllerGains | float | None, where: str,
            method: str) -> LoopSpec:
    """The loop to replay a log with: the given one, else the one its metadata records.

    Raises:
        InputError: neither (a log that states no controller, and no ``--controller-gains``).
    """
    ratio = max(1, int(round(_DRIVER_RATE * dt)))
    if given is not None:
        gains = given if isinstance(given, ControllerGains) else None
        bandwidth = float(given) if not isinstance(given, ControllerGains) else 5.0
        return LoopSpec(gains, bandwidth, ratio / dt, 0, "given")
    sim = metadata.get("sim") if isinstance(metadata, dict) else None
    law = sim.get("controller") if isinstance(sim, dict) else None
    if not isinstance(law, dict) or not all(k in law for k in ("kp", "ki", "kd", "kff_vel", "kff_acc")):
        raise InputError(f"{where}: --method {method} simulates the closed loop, and this log's metadata states no "
                         "controller (not a sysid record run); give the loop as --controller-gains KP,KD (a PD per "
                         "joint) or --controller-gains bandwidth=HZ, or fit with --method ols")
    joints = tuple(metadata.get("joints") or law["kp"].keys())
    gains = ControllerGains(**{k: np.array([float(law[k][j]) for j in joints]) for k in
                               ("kp", "ki", "kd", "kff_vel", "kff_acc")},
                            bandwidth_hz=law.get("bandwidth_hz"), derivative_filter_hz=law.get("derivative_filter_hz"))
    # the replay's encoder is exact: a quantised one would put its steps into the simulated states
    # (noise in the instruments, and an output error that is not smooth in φ)
    return LoopSpec(gains, float(law.get("bandwidth_hz") or 5.0), float(sim.get("driver_rate_hz", ratio / dt)),
                    0, "recorded")


def _driven(robot: RobotSpec) -> RobotSpec:
    """The robot with a unit drive (N = 1, K = 1 N·m/A, no rotor, no current limit) on every joint
    that has no motor: the replay commands joint torques, a motor only converts and limits them."""
    missing = [j for j in robot.joints if robot.drives[j].motor is None]
    if not missing:
        return robot
    drives = dict(robot.drives)
    for joint in missing:
        drives[joint] = replace(drives[joint], motor=MotorSpec(gear_ratio=1.0, torque_constant=1.0, joint=joint))
    return replace(robot, drives=drives)


def model_of(regressor: Regressor, phi: np.ndarray) -> TrueRobot:
    """The robot of parameters φ (p,) as the simulator integrates it (module docstring)."""
    from sysid.estimation.consistency import nearest_consistent

    robot = _driven(regressor.robot)
    phi = np.asarray(phi, dtype=float).copy()
    for k in range(regressor.n_inertial // 10):
        if not physically_consistent(phi[10 * k:10 * k + 10]):
            phi[10 * k:10 * k + 10] = nearest_consistent(phi[10 * k:10 * k + 10])
    model = regressor.friction
    kept = tuple(tuple(t for t in terms if not (TERM_BY_NAME[t].in_mass_matrix or t == "fo")) for terms in model.terms)
    friction = FrictionModel(model.joints, kept, model.coulomb_eps, model.stribeck_velocity, exclusive=False)
    names = Regressor(robot, friction).names
    index = {name: i for i, name in enumerate(regressor.names)}
    armature = regressor.armature_known().copy()
    offset = np.zeros(robot.dof)
    for j, joint in enumerate(robot.joints):
        if f"{joint}.Ia" in index:
            armature[j] += max(phi[index[f"{joint}.Ia"]], 0.0)
        if f"{joint}.fo" in index:
            offset[j] = phi[index[f"{joint}.fo"]]
    return TrueRobot(robot=robot, parameters=np.array([phi[index[n]] for n in names]), names=names, offset=offset,
                     armature=armature, friction=friction)


def _reference(t: np.ndarray, q_ref: np.ndarray, dq_ref: np.ndarray, joints: tuple[str, ...]) -> Trajectory:
    ddq_ref = np.gradient(dq_ref, t, axis=0)
    return Trajectory(t=t - t[0], q=q_ref, dq=dq_ref, ddq=ddq_ref, joints=joints, source="recorded reference")


def simulate_run(regressor: Regressor, phi: np.ndarray, t: np.ndarray, q_ref: np.ndarray, dq_ref: np.ndarray,
                 loop: LoopSpec) -> tuple[np.ndarray, np.ndarray]:
    """The run replayed in closed loop on the model of φ, at the log's samples.

    Args:
        regressor: the fitted regressor (its robot, friction terms and known armature).
        phi: (p,) parameters.
        t: (N,) log times [s], uniform; q_ref, dq_ref: (N, n) reference [rad, rad/s].
        loop: the controller and its rate.

    Returns:
        Encoder positions (N, n) [rad] and driver velocities (N, n) [rad/s] of the replay.

    Raises:
        SolverError: the replay diverged (non-finite states).
    """
    dt = float(t[1] - t[0])
    ticks = max(1, int(round(loop.driver_rate * dt)))
    config = PlantConfig(driver_rate=ticks / dt, bandwidth_hz=loop.bandwidth_hz,
                         sensors=SensorModel(current_noise=0.0, current_resolution=0.0,
                                             encoder_counts=loop.encoder_counts),
                         coulomb_eps=regressor.friction.coulomb_eps or PlantConfig().coulomb_eps)
    truth = model_of(regressor, phi)
    robot = truth.robot
    plant = SimulatedRobot(robot, truth, config, gains=loop.gains)
    settings = SimSettings(rate=1.0 / dt, plant=config)
    settings = replace(settings, rate=config.driver_rate / ticks)
    reference = _reference(np.asarray(t, dtype=float), q_ref, dq_ref, tuple(robot.joints))
    q, dq = [], []
    for block in iter_simulation(plant, reference, settings, block_samples=500):
        q.append(block.q)
        dq.append(block.dq)
    q_s, dq_s = np.concatenate(q), np.concatenate(dq)
    if not (np.isfinite(q_s).all() and np.isfinite(dq_s).all()):
        bad = int(np.argwhere(~np.isfinite(q_s) | ~np.isfinite(dq_s))[0][0])
        raise SolverError(f"the closed-loop replay diverged at t = {bad * dt:.3g} s (the loop does not hold this "
                          "model: give other --controller-gains, e.g. a lower bandwidth)")
    n = len(t)
    if q_s.shape[0] < n:  # rounding of the duration: the last sample held
        pad = n - q_s.shape[0]
        q_s = np.vstack([q_s, np.repeat(q_s[-1:], pad, axis=0)])
        dq_s = np.vstack([dq_s, np.repeat(dq_s[-1:], pad, axis=0)])
    return q_s[:n], dq_s[:n]
