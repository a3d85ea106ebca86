"""The paper's interaction experiments, simulated: range switching (α), handshake, hug.

Each scenario puts the simulated ever6 (its TRUE parameters) under the 10 ms runtime of
:mod:`sysid.runtime.loop`: the observer estimates the person's torque from current and
encoder with the model it is given (identified params.json normally), the variable
admittance modifies the trajectory, the drivers follow it. The person is a model
(:mod:`sysid.runtime.human`) with an intent. Metrics are the ones the paper's figures show.

* ``alpha`` (Fig. 9): the operator moves joint 4 up and down past θ_u = 100° and θ_l = 30°;
  ``overshoot_upper_deg`` / ``overshoot_lower_deg`` say how far past the bounds the arm went.
* ``handshake`` (Fig. 11–16): repetitive handshake at joints 1 and 4, then the person lowers
  the hand; ``mean_abs_tau_ext_after_pose_change`` is smaller with the variable reference
  (Fig. 14) than with the fixed one (Fig. 15); phase-plot extents before and after (Fig. 12, 16).
* ``hug`` (Fig. 18–20): from Table 5's initial to final posture around a body of a given width;
  ``final_modification_deg`` per joint is larger for the larger body (Fig. 20).
"""

from __future__ import annotations

from typing import Any

import math
from dataclasses import dataclass, field, replace

import numpy as np

from sysid.errors import InputError
from sysid.kinematics.minjerk import minjerk_profile
from sysid.model.registry import load_robot
from sysid.runtime.admittance import VariableAdmittance, damping_ratio_check
from sysid.runtime.dynamics import RigidBodyModel, identified_dynamics, nominal_dynamics
from sysid.runtime.human import BodyContact, HandCoupling
from sysid.runtime.loop import InteractionLog, run_interaction
from sysid.runtime.observer import MomentumObserver, ObserverGains
from sysid.runtime.presets import TABLE5_FINAL_DEG, TABLE5_INITIAL_DEG, preset

__all__ = ["MAX_DURATION_S", "MIN_DURATION_S", "ScenarioSpec", "ScenarioResult", "run_scenario", "SCENARIOS"]

SCENARIOS = ("alpha", "handshake", "hug")
PERIOD = 0.01  # the paper's 10 ms control loop
# an hour of 100 Hz interaction (360 000 ticks, ~10 min of simulation); 1e9 s ran with no end
MAX_DURATION_S = 3600.0
# the loop needs two ticks to log a step; the handshake's metrics compare 2-8 s with 10 s on
MIN_DURATION_S = {"alpha": 2 * PERIOD, "handshake": 11.0, "hug": 2 * PERIOD}
#: The handshake partner: a relaxed arm (joint-space stiffness 3 N·m/rad, damping 0.5 N·m·s/rad,
#: softer than the robot's active stiffness K_a), shaking at 1 Hz by 4° at joint 1 and 8° at joint 4.
HAND_K = (3.0, 3.0)
SHAKE_F = 1.0
SHAKE_A = (4.0, 8.0)


@dataclass(frozen=True)
class ScenarioSpec:
    """What to simulate.

    Attributes:
        name: alpha, handshake or hug.
        robot: bundled robot name (ever6).
        model: ``params`` (an identified params.json, the default), ``nominal`` or ``truth``.
        params: path of params.json when model == "params".
        alpha: apply eq. 20 (alpha scenario).
        reference: ``variable`` (eq. 22) or ``fixed`` (handshake).
        target_width: body width [m] (hug).
        observer_gain: L [1/s] for every joint.
        duration: run time [s]; None for the scenario's own.
        seed: measurement-noise seed; truth_seed: the simulated robot.
    """

    name: str
    robot: str = "ever6"
    model: str = "params"
    params: str | None = None
    alpha: bool = True
    reference: str = "variable"
    target_width: float = 0.5
    observer_gain: float = 50.0
    duration: float | None = None
    seed: int = 0
    truth_seed: int | None = None

    def __post_init__(self) -> None:
        if self.name not in SCENARIOS:
            raise InputError(f"unknown scenario {self.name!r}; choose one of {list(SCENARIOS)}")
        if self.model not in ("params", "nominal", "truth"):
            raise InputError(f"observer model must be params, nominal or truth, got {self.model!r}")
        if self.model == "params" and not self.params:
            raise InputError("the runtime needs identified parameters: give --params params.json "
                             "(or --model nominal / --model truth explicitly)")
        if self.reference not in ("variable", "fixed"):
            raise InputError(f"--reference must be variable or fixed, got {self.reference!r}")
        if not (0.1 <= self.target_width <= 1.0):
            raise InputError(f"--target-width must be 0.1..1.0 m, got {self.target_width}")
        low = MIN_DURATION_S.get(self.name, 2 * PERIOD)
        if self.duration is not None and not (low <= self.duration <= MAX_DURATION_S):
            why = ("its pose change at 8 s is measured from 10 s on" if self.name == "handshake"
                   else "at least two control periods")
            raise InputError(f"--duration must be {low:g}..{MAX_DURATION_S:g} s for {self.name} ({why}), got "
                             f"{self.duration!r}; omit it for the scenario's own length")
        if not (math.isfinite(self.observer_gain) and self.observer_gain > 0.0):
            raise InputError(f"--gain must be a finite observer gain > 0 1/s, got {self.observer_gain!r}")


@dataclass(frozen=True)
class ScenarioResult:
    """A finished scenario: its metrics, the log and the robot it ran on."""

    spec: ScenarioSpec
    metrics: dict
    log: InteractionLog
    joints: tuple[str, ...]
    warnings: tuple[str, ...] = field(default=())
    robot: Any = field(default=None, repr=False)  # the RobotSpec it ran on (its lock angles), for clearance


def _dynamics(spec: ScenarioSpec, robot, plant) -> RigidBodyModel:
    if spec.model == "params":
        return identified_dynamics(robot, spec.params)
    if spec.model == "nominal":
        return nominal_dynamics(robot)
    truth = plant.truth
    law = truth.friction_law()
    others = {t: v for t, v in law.values.items() if t not in ("fv", "fc", "fo")}
    return RigidBodyModel(robot.joints, truth.model.copy(), truth.viscous, truth.coulomb, truth.offset,
                          plant.config.coulomb_eps, "truth", others, law.stribeck_velocity)


def _deg(names: tuple[str, ...], values: np.ndarray) -> dict[str, float]:
    return {n: float(math.degrees(v)) for n, v in zip(names, values)}


def _setup(spec: ScenarioSpec, locked: dict[str, float]):
    from sysid.acquisition import SimulatedRobot
    from sysid.acquisition.truth import DEFAULT_TRUTH_SEED

    robot = load_robot(spec.robot)
    robot = robot.select(locked=locked) if locked else robot
    plant = SimulatedRobot(robot, seed=spec.seed, truth_seed=spec.truth_seed or DEFAULT_TRUTH_SEED)
    dynamics = _dynamics(spec, robot, plant)
    observer = MomentumObserver(dynamics, ObserverGains(np.full(robot.dof, spec.observer_gain)), PERIOD)
    return robot, plant, observer


def _index(robot, names: list[str]) -> tuple[int, ...]:
    missing = [n for n in names if n not in robot.joints]
    if missing:
        raise InputError(f"scenario needs joints {missing}, which {robot.name} does not identify")
    return tuple(robot.joints.index(n) for n in names)


def _run(spec, robot, plant, observer, joints, admitted_names, hold_deg, person, duration, plan=None):
    idx = _index(robot, admitted_names)
    warnings = damping_ratio_check(list(joints))
    lim = robot.limit_arrays()
    admittance = VariableAdmittance(tuple(joints), PERIOD, lim["lower"][list(idx)], lim["upper"][list(idx)])
    q_hold = np.radians([hold_deg.get(n, 0.0) for n in robot.joints])
    q0 = q_hold.copy()
    q0[list(idx)] = admittance.theta_m
    plant.reset(q0)
    log = run_interaction(plant, observer, admittance, idx, q_hold, person.torque, duration, PERIOD, plan)
    return idx, log, tuple(warnings)


def _alpha(spec: ScenarioSpec) -> ScenarioResult:
    robot, plant, observer = _setup(spec, {})
    joint = preset("alpha", use_alpha=spec.alpha)["joint4"]
    joints = [replace(joint, name="r_joint4")]
    duration = spec.duration or 18.0
    period = 6.0
    j = robot.joints.index("r_joint4")

    def intent(t: float) -> tuple[np.ndarray, np.ndarray]:  # the operator's hand: 20°..110° and back
        w = 2 * math.pi / period
        return (np.radians([65.0 + 45.0 * math.sin(w * t)]), np.radians([45.0 * w * math.cos(w * t)]))

    person = HandCoupling((j,), np.array([8.0]), np.array([0.5]), intent, robot.dof)
    hold = {"r_joint1": 30.0, "r_joint2": 10.0}
    _, log, warnings = _run(spec, robot, plant, observer, joints, ["r_joint4"], hold, person, duration)
    q4 = np.degrees(log.q[:, j])
    metrics = {
        "overshoot_upper_deg": float(max(0.0, q4.max() - joint.upper_deg)),
        "overshoot_lower_deg": float(max(0.0, joint.lower_deg - q4.min())),
        "joint4_range_deg": [float(q4.min()), float(q4.max())],
        "theta_u_deg": joint.upper_deg, "theta_l_deg": joint.lower_deg, "alpha": spec.alpha,
        "peak_alpha": float(np.max(log.alpha)),
    }
    return ScenarioResult(spec, metrics, log, robot.joints, warnings, robot)


def _extents(q: np.ndarray, dq: np.ndarray) -> dict[str, list[float]]:
    return {"theta_deg": [float(np.degrees(q.min())), float(np.degrees(q.max()))],
            "dtheta_deg_s": [float(np.degrees(dq.min())), float(np.degrees(dq.max()))]}


def _handshake(spec: ScenarioSpec) -> ScenarioResult:
    robot, plant, observer = _setup(spec, {})
    gamma = None if spec.reference == "variable" else 0.0
    table = preset("handshake")
    joints = [replace(table[k], name=f"r_{k}", **({} if gamma is None else {"gamma_deg": gamma}))
              for k in ("joint1", "joint4")]
    duration = spec.duration or 20.0
    t_change, ramp = 8.0, 1.0
    f_shake = SHAKE_F
    names = ["r_joint1", "r_joint4"]
    idx = _index(robot, names)
    centre0 = np.array([0.0, 60.0])
    centre1 = np.array([8.0, 40.0])  # after lowering the hand (the paper: 7.83° and 40.69°)
    amplitude = np.array(SHAKE_A)

    def intent(t: float) -> tuple[np.ndarray, np.ndarray]:
        s = min(max((t - t_change) / ramp, 0.0), 1.0)
        blend = s * s * (3 - 2 * s)
        dblend = (6 * s - 6 * s * s) / ramp if 0 < s < 1 else 0.0
        w = 2 * math.pi * f_shake
        centre = centre0 + blend * (centre1 - centre0)
        theta = centre + amplitude * math.sin(w * t)
        dtheta = dblend * (centre1 - centre0) + amplitude * w * math.cos(w * t)
        return np.radians(theta), np.radians(dtheta)

    person = HandCoupling(idx, np.array(HAND_K), np.array([0.5, 0.5]), intent, robot.dof)
    _, log, warnings = _run(spec, robot, plant, observer, joints, names, {"r_joint2": 10.0}, person, duration)
    after = log.t >= t_change + 2.0
    before = (log.t >= 2.0) & (log.t < t_change)
    est = np.abs(log.tau_ext_est[:, list(idx)])
    true = np.abs(log.tau_ext_true[:, list(idx)])
    metrics = {
        "reference": spec.reference,
        "mean_abs_tau_ext_after_pose_change": float(np.mean(est[after])),
        "mean_abs_tau_ext_after_pose_change_per_joint": dict(zip(names, map(float, est[after].mean(axis=0)))),
        "mean_abs_tau_ext_true_after_pose_change": float(np.mean(true[after])),
        "mean_abs_tau_ext_before_pose_change": float(np.mean(est[before])),
        "final_reference_deg": dict(zip(names, map(float, np.degrees(log.theta_d[-1])))),
        "phase_extents_before": {n: _extents(log.q[before, i], log.dq[before, i]) for n, i in zip(names, idx)},
        "phase_extents_after": {n: _extents(log.q[after, i], log.dq[after, i]) for n, i in zip(names, idx)},
        "pose_change_s": t_change,
    }
    return ScenarioResult(spec, metrics, log, robot.joints, warnings, robot)


def _hug(spec: ScenarioSpec) -> ScenarioResult:
    locked = {f"{s}_joint3": math.radians(TABLE5_INITIAL_DEG["joint3"]) for s in "lr"}
    robot, plant, observer = _setup(spec, locked)
    table = preset("hug")
    names = [f"{s}_{k}" for s in "lr" for k in ("joint2", "joint4")]
    joints = [replace(table[n[2:]], name=n) for n in names]
    duration = spec.duration or 9.0
    start, move = 1.0, 3.0
    q_init = np.array([TABLE5_INITIAL_DEG[n[2:]] for n in names])
    q_final = np.array([TABLE5_FINAL_DEG[n[2:]] for n in names])

    def plan(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        x, xd, xdd = minjerk_profile(np.radians(q_init), np.radians(q_final), move, np.array([t - start]))
        return x[0], xd[0], xdd[0]

    frames = [f"{s}_{f}" for s in "lr" for f in ("link5", "link6", "hand")]
    body = BodyContact(plant.truth.model, frames, width=spec.target_width)
    hold = {f"{s}_joint1": TABLE5_INITIAL_DEG["joint1"] for s in "lr"}
    idx, log, warnings = _run(spec, robot, plant, observer, joints, names, hold, body, duration, plan)
    final = np.degrees(log.q[-1, list(idx)])
    modification = q_final - final
    metrics = {
        "target_width_m": spec.target_width,
        "final_modification_deg": dict(zip(names, map(float, np.abs(modification)))),
        "final_angles_deg": dict(zip(names, map(float, final))),
        "planned_final_deg": dict(zip(names, map(float, q_final))),
        "final_reference_deg": dict(zip(names, map(float, np.degrees(log.theta_d[-1])))),
        "peak_abs_tau_ext_est": dict(zip(names, map(float, np.max(np.abs(log.tau_ext_est[:, list(idx)]), axis=0)))),
    }
    return ScenarioResult(spec, metrics, log, robot.joints, warnings, robot)


def run_scenario(spec: ScenarioSpec) -> ScenarioResult:
    """Run one scenario."""
    return {"alpha": _alpha, "handshake": _handshake, "hug": _hug}[spec.name](spec)
