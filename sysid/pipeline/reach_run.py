"""The reaching task of seed 001 run on the simulated robot: plan, PID at 8 ms, gravity feed-forward.

:func:`run_reach` plans the reach of one arm (:func:`~sysid.kinematics.plan_reach`), then
runs it tick by tick on :class:`~sysid.acquisition.SimulatedRobot` — the true robot of the
acquisition work (parameters drawn from the truth seed, the one ``sysid record`` uses by
default) — with :class:`~sysid.runtime.pid.JointPID` in place of the drivers' position loop
and, optionally, a :class:`~sysid.runtime.gravity.GravityCompensation` feed-forward. The
other arm holds its start pose under the same PID. One tick: the encoder is read, the PID
computes the torque from this tick's reference and reading, the torque acts over this tick
(no sample of delay between blocks).

Figures (all from the true motion): the tool's final distance from the target, the settling
time (from the start of the move until the distance stays within ``settle_tolerance_m``),
the peak joint speed, and whether the output saturated.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from sysid.acquisition.plant import PlantConfig, SimulatedRobot
from sysid.acquisition.truth import DEFAULT_TRUTH_SEED, draw_true_robot
from sysid.errors import InputError, JointMismatchError, LimitViolationError
from sysid.kinematics.chain import ARMS, arm_chain, end_effector_position
from sysid.kinematics.ik import IKSettings
from sysid.kinematics.plan import PLAN_METHODS, ReachPlan, plan_reach
from sysid.regressor.identified import IdentifiedModel
from sysid.model.registry import load_robot
from sysid.model.robot import RobotSpec
from sysid.runtime.gravity import GravityCompensation
from sysid.runtime.pid import CONTROL_PERIOD_S, DEFAULT_BANDWIDTH_HZ, DEFAULT_INTEGRAL_TIME_S, JointPID, PIDGains

MAX_RUN_S = 3600.0  # longest move or hold of one reach (an hour of 8 ms ticks, ~450 000 steps)

__all__ = ["MAX_RUN_S", "REST_POSE_DEG", "ReachSpec", "ReachResult", "reach", "run_reach", "settling_time"]

#: Start pose of each arm [deg]: hanging (joint 1 at ∓90°), elbow bent 30° forward (off the
#: stretched-arm singularity). The left pose is the mirror of the right one.
REST_POSE_DEG: dict[str, tuple[float, ...]] = {"right": (-90.0, 0.0, 0.0, -30.0), "left": (90.0, 0.0, 0.0, -30.0)}


@dataclass(frozen=True)
class ReachSpec:
    """What to reach and how.

    Attributes:
        arm: ``"right"`` or ``"left"``.
        target: (3,) tool target [m], global base frame.
        tmove_s: duration of the planned move [s].
        hold_s: run time after the move [s] (the reference holds the target).
        dt: control period [s] (the report's 8 ms by default), 1/dt in 100..20000 Hz.
        plan: ``"cartesian"`` (minimum-jerk line + differential IK) or ``"joint"``.
        start_deg: start angles [deg] of the joints that differ from :data:`REST_POSE_DEG`,
            by joint name (either arm).
        settle_tolerance_m: band of the settling time [m], > 0.
        bandwidth_hz: PD bandwidth of the PID tuning [Hz] (see :meth:`PIDGains.tuned`).
        integral_time_s: integral time constant T_i of the PID tuning [s].
        gains: explicit PID gains for every robot joint; None tunes them from the nominal
            inertia at the start pose.
        truth_seed: seed of the true robot. seed: seed of the measurement noise.
        collision: a collision YAML replacing or extending the robot's shapes (``--collision``), or None.

    Raises:
        InputError: an unknown arm or plan, a bad target, period or tolerance.
    """

    arm: str
    target: tuple[float, float, float]
    tmove_s: float = 2.0
    hold_s: float = 3.0
    dt: float = CONTROL_PERIOD_S
    plan: str = "cartesian"
    start_deg: Mapping[str, float] = field(default_factory=dict)
    settle_tolerance_m: float = 1e-3
    bandwidth_hz: float = DEFAULT_BANDWIDTH_HZ
    integral_time_s: float = DEFAULT_INTEGRAL_TIME_S
    gains: PIDGains | None = None
    truth_seed: int = DEFAULT_TRUTH_SEED
    seed: int = 0
    collision: str | None = None

    def __post_init__(self) -> None:
        if self.arm not in ARMS:
            raise InputError(f"arm: expected one of {list(ARMS)}, got {self.arm!r}; use --arm right or --arm left")
        if self.plan not in PLAN_METHODS:
            raise InputError(f"plan: expected one of {list(PLAN_METHODS)}, got {self.plan!r}; use --plan joint")
        target = tuple(float(v) for v in np.asarray(self.target, dtype=float).reshape(-1))
        if len(target) != 3 or not all(math.isfinite(v) for v in target):
            raise InputError(f"target: expected 3 finite coordinates X Y Z [m], got {list(target)}")
        object.__setattr__(self, "target", target)
        rate = 1.0 / self.dt if self.dt > 0 else math.inf
        if not (math.isfinite(self.dt) and 100.0 - 1e-9 <= rate <= 20000.0):
            raise InputError(f"control period: expected 0.05 ms..10 ms, got {self.dt!r} s; the report's is 0.008")
        if not (math.isfinite(self.settle_tolerance_m) and self.settle_tolerance_m > 0.0):
            raise InputError(f"settle tolerance: expected a distance > 0 m, got {self.settle_tolerance_m!r}")
        for flag, value in (("--tmove", self.tmove_s), ("--hold", self.hold_s)):
            if not (value <= MAX_RUN_S):  # 1e9 s allocated 931 GiB of plan; NaN and inf fail here too
                raise InputError(f"{flag} {value!r}: expected at most {MAX_RUN_S:g} s of simulated run")
        for flag, value in (("--bandwidth", self.bandwidth_hz), ("--integral-time", self.integral_time_s)):
            if not (math.isfinite(value) and value > 0.0):
                raise InputError(f"{flag} {value!r}: expected a finite value > 0 (default "
                                 f"{DEFAULT_BANDWIDTH_HZ if flag == '--bandwidth' else DEFAULT_INTEGRAL_TIME_S:g})")
        object.__setattr__(self, "start_deg", dict(self.start_deg))


@dataclass(frozen=True, eq=False)
class ReachResult:
    """A reach run and its figures.

    Attributes:
        robot: robot name. spec: the request. gravity: ``"none"``, ``"nominal"`` or ``"identified"``.
        plan: the reference. joints: the robot's joints (columns of q and tau).
        t: (N,) times [s], the plan's (the last row is the state after the last tick).
        q: (N, n) true joint angles [rad]. dq: (N, n) true velocities [rad/s].
        tau: (N − 1, n) motor torque applied over each tick [N·m].
        saturated_ticks: (N − 1, n) bool, output at its limit.
        tool: (N, 3) true tool position [m]. error: (N,) distance to the target [m].
        final_error_m: error at the end [m]. settling_time_s: see :func:`settling_time`
            (None: not settled). peak_joint_velocity: largest |dq| of the arm's joints
            [rad/s]. saturated: whether any joint's output saturated.
        gains: the PID gains used.
    """

    robot: str
    spec: ReachSpec
    gravity: str
    plan: ReachPlan
    joints: tuple[str, ...]
    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    tau: np.ndarray
    saturated_ticks: np.ndarray
    tool: np.ndarray
    error: np.ndarray
    final_error_m: float
    settling_time_s: float | None
    peak_joint_velocity: float
    saturated: bool
    gains: PIDGains
    velocity_limit: np.ndarray | None = None  # (n,) [rad/s] of the robot's joints; None: not checked

    def __post_init__(self) -> None:
        if not (np.isfinite(self.q).all() and np.isfinite(self.tau).all()):
            raise InputError("reach result: the simulation diverged (non-finite state); lower the gains or the period")

    def failures(self) -> list[str]:
        """Why the reach missed its goal, one line each (empty: settled, every joint within its limit)."""
        out = []
        band = 1e3 * self.spec.settle_tolerance_m
        if self.settling_time_s is None:
            out.append(f"never settled: final error {1e3 * self.final_error_m:.1f} mm, outside the {band:g} mm band "
                       "(--settle-mm) at the end of the run; give a longer --hold, a reachable --target or "
                       "gravity compensation (--params/--nominal-gravity)")
        if self.velocity_limit is not None:
            arm_idx = [self.joints.index(j) for j in self.plan.joints]
            peak = np.abs(self.dq[:, arm_idx]).max(axis=0)
            limit = np.asarray(self.velocity_limit)[arm_idx]
            for j, v, lim in zip(self.plan.joints, peak, limit):
                if v > lim:
                    out.append(f"{j} moved at {v:.2f} rad/s, over its {lim:.2f} rad/s limit; give a longer "
                               "--tmove or --plan joint")
        return out

    def summary(self) -> dict:
        """The figures as a JSON-friendly dict (what ``sysid reach --json`` prints)."""
        arm_idx = [self.joints.index(j) for j in self.plan.joints]
        peak = np.abs(self.dq[:, arm_idx]).max(axis=0)
        failures = self.failures()
        return {
            "goal_met": not failures, "failures": failures,
            "robot": self.robot, "arm": self.spec.arm, "target": list(self.spec.target), "gravity": self.gravity,
            "final_error_m": self.final_error_m, "settling_time_s": self.settling_time_s,
            "peak_joint_velocity": self.peak_joint_velocity, "saturated": self.saturated,
            "saturated_ticks": int(self.saturated_ticks.any(axis=1).sum()),
            "peak_joint_velocity_per_joint": dict(zip(self.plan.joints, peak.tolist())),
            "final_tool_position_m": self.tool[-1].tolist(),
            "plan": self.plan.method, "tmove_s": self.spec.tmove_s, "duration_s": float(self.t[-1]),
            "control_period_s": self.spec.dt, "settle_tolerance_m": self.spec.settle_tolerance_m,
            "plan_peak_joint_velocity": float(self.plan.peak_velocity().max()),
            "q_goal_deg": dict(zip(self.plan.joints, np.degrees(self.plan.q_goal).tolist())),
            "truth_seed": self.spec.truth_seed,
            "pid_tuning": None if self.spec.gains is not None else {
                "bandwidth_hz": self.spec.bandwidth_hz, "integral_time_s": self.spec.integral_time_s},
            "pid": self.gains.as_dict(self.joints),
        }


def settling_time(t: np.ndarray, error: np.ndarray, tolerance: float) -> float | None:
    """First time after which ``error`` stays within ``tolerance`` to the end.

    Args:
        t: (N,) times [s]. error: (N,) distances [m]. tolerance: band [m].

    Returns:
        The time [s], or None when the last sample is outside the band.
    """
    outside = np.flatnonzero(np.asarray(error) > tolerance)
    if outside.size == 0:
        return float(t[0])
    if outside[-1] == len(t) - 1:
        return None
    return float(t[outside[-1] + 1])


def _start_pose(robot: RobotSpec, start_deg: Mapping[str, float]) -> np.ndarray:
    unknown = sorted(set(start_deg) - set(robot.joints))
    if unknown:
        raise JointMismatchError(f"start pose: unknown joint(s) {unknown}; the robot's joints are {list(robot.joints)}")
    pose = {}
    for arm, angles in REST_POSE_DEG.items():  # joint names from the robot's DH tables, not a naming rule
        pose.update(zip(arm_chain(arm, robot.name).joints, angles))
    pose.update(start_deg)
    lim = robot.limit_arrays()
    q0 = np.array([math.radians(pose.get(j, 0.0)) for j in robot.joints])
    bad = [j for j, v, lo, hi in zip(robot.joints, q0, lim["lower"], lim["upper"]) if not lo - 1e-9 <= v <= hi + 1e-9]
    if bad:
        raise LimitViolationError(f"start pose: {bad} outside the joint limits; give --start JOINT=DEG within them")
    return q0


def run_reach(robot: RobotSpec, spec: ReachSpec, gravity: GravityCompensation | None = None,
              ik: IKSettings | None = None) -> ReachResult:
    """Plan and run one reach on the simulated robot (see the module docstring).

    Args:
        robot: the robot (``vsa_torso`` with both arms' joints, or a subset containing the
            reaching arm's four joints).
        spec: target, timing, PID tuning, seeds.
        gravity: the feed-forward, or None for none (the report's controller).
        ik: IK settings of the plan.

    Returns:
        The :class:`ReachResult`.

    Raises:
        JointMismatchError: the robot lacks a joint of the arm, or the compensation another.
        UnreachableTargetError: the target is out of reach.
        LimitViolationError: the plan is faster than the joints' velocity limit.
    """
    chain = arm_chain(spec.arm, robot.name)
    missing = [j for j in chain.joints if j not in robot.joints]
    if missing:
        raise JointMismatchError(f"reach with the {spec.arm} arm needs joints {missing} moving; load the robot "
                                 "with them identified (e.g. --joints all)")
    if gravity is not None and tuple(gravity.joints) != tuple(robot.joints):
        raise JointMismatchError(f"gravity compensation is for joints {list(gravity.joints)}, the robot has "
                                 f"{list(robot.joints)}; fit with the same --joints")
    q0 = _start_pose(robot, spec.start_deg)
    arm_idx = np.array([robot.joints.index(j) for j in chain.joints])
    plan = plan_reach(chain, q0[arm_idx], spec.target, tmove=spec.tmove_s, hold_s=spec.hold_s, dt=spec.dt,
                      method=spec.plan, ik=ik)
    lim = robot.limit_arrays()
    ratio = plan.peak_velocity() / lim["velocity"][arm_idx]
    if (ratio > 1.0).any():
        k = int(np.argmax(ratio))
        # would a longer move do? a minimum-jerk plan's speed scales as 1/tmove unless the path runs
        # through a singularity (the differential IK's joint speed then does not come down): try it
        longer = spec.tmove_s * float(ratio.max()) * 1.25
        slower = plan_reach(chain, q0[arm_idx], spec.target, tmove=longer, hold_s=spec.hold_s, dt=spec.dt,
                            method=spec.plan, ik=ik)
        fits = bool((slower.peak_velocity() <= lim["velocity"][arm_idx]).all())
        advice = (f"use --tmove {math.ceil(longer):g} or longer" if fits else
                  f"a longer --tmove does not help (at {longer:.3g} s the plan still needs "
                  f"{slower.peak_velocity().max():.2f} rad/s: the path passes near a singularity); "
                  f"try {'--plan joint' if spec.plan == 'cartesian' else 'another target'}")
        raise LimitViolationError(
            f"the plan needs {plan.peak_velocity()[k]:.2f} rad/s at {chain.joints[k]}, its limit is "
            f"{lim['velocity'][arm_idx][k]:.2f} rad/s; {advice}"
        )
    from sysid.collision.refusal import refuse_collisions  # the reaching arm must not hit the torso or other arm

    q_plan = np.tile(q0, (plan.t.size, 1))
    q_plan[:, arm_idx] = plan.q
    rates = [np.zeros_like(q_plan), np.zeros_like(q_plan)]
    rates[0][:, arm_idx], rates[1][:, arm_idx] = plan.dq, plan.ddq
    refuse_collisions(robot, plan.t, q_plan, rates[0], rates[1], f"the reach plan to {list(spec.target)}",
                      "choose another target or start pose", collision=spec.collision)
    if spec.gains is None:
        inertia = np.diag(pin.crba(robot.model, robot.model.createData(), q0)).copy()
        gains = PIDGains.tuned(inertia, spec.bandwidth_hz, spec.integral_time_s)
    else:
        gains = spec.gains
    if gains.n_joints != robot.dof:
        raise InputError(f"PID gains: expected {robot.dof} joints, got {gains.n_joints}")
    torque_limit = np.array([m.torque_limit for m in robot.motors], dtype=float)
    pid = JointPID(gains, spec.dt, torque_limit, lim["lower"], lim["upper"], feedforward=gravity)
    truth = draw_true_robot(robot, spec.truth_seed)
    plant = SimulatedRobot(robot, truth, PlantConfig(driver_rate=1.0 / spec.dt), seed=spec.seed, controller=pid)
    plant.reset(q0, hold=False)
    pid.reset(plant.gravity(q0) + truth.offset, q_ref=q0)  # the start pose has been held for a while
    n_ticks, n = plan.n_ticks - 1, robot.dof  # the state after the last tick is the plan's last time
    q = np.empty((n_ticks + 1, n))
    dq = np.empty((n_ticks + 1, n))
    tau = np.empty((n_ticks, n))
    sat = np.empty((n_ticks, n), dtype=bool)
    q_ref, dq_ref, ddq_ref = q0.copy(), np.zeros(n), np.zeros(n)
    for k in range(n_ticks):
        q_ref[arm_idx], dq_ref[arm_idx], ddq_ref[arm_idx] = plan.q[k], plan.dq[k], plan.ddq[k]
        plant.step(q_ref, dq_ref, ddq_ref)
        last = plant.last
        q[k], dq[k], tau[k], sat[k] = last.q, last.dq, last.tau_motor, last.saturated
    q[-1], dq[-1] = plant.state
    t = plan.t
    tool = end_effector_position(chain, q[:, arm_idx])
    error = np.linalg.norm(tool - np.asarray(spec.target), axis=1)
    return ReachResult(
        robot=robot.name, spec=spec, gravity="none" if gravity is None else gravity.source, plan=plan, joints=robot.joints, t=t, q=q,
        dq=dq, tau=tau, saturated_ticks=sat, tool=tool, error=error, final_error_m=float(error[-1]),
        settling_time_s=settling_time(t, error, spec.settle_tolerance_m),
        peak_joint_velocity=float(np.abs(dq[:, arm_idx]).max()), saturated=bool(sat.any()), gains=gains,
        velocity_limit=np.asarray(lim["velocity"], dtype=float),
    )


def reach(
    robot: str | Path, spec: ReachSpec, *, params: IdentifiedModel | str | Path | None = None,
    nominal_gravity: bool = False,
    motors: str | Path | None = None,
) -> ReachResult:
    """``sysid reach``: load the robot (and the params), choose the compensation, run the reach.

    Args:
        robot: bundled robot name (``vsa_torso``).
        spec: target, timing, PID tuning, seeds.
        params: an identified model or the params.json of ``sysid fit``: gravity compensation
            from the identified parameters (the robot is loaded with the file's joints and lock angles).
        nominal_gravity: gravity compensation from the nominal model instead.
        motors: a motors YAML replacing the bundled one.

    Raises:
        InputError: both ``params`` and ``nominal_gravity``, or a bad params file.
        JointMismatchError: params fitted on another robot or joints without the arm.
    """
    if params is not None and nominal_gravity:
        raise InputError("--params and --nominal-gravity exclude each other: give one compensation (or neither)")
    if params is None:
        spec_robot = load_robot(robot, motors=motors, joints=[])
        gravity = GravityCompensation.nominal(spec_robot) if nominal_gravity else None
        return run_reach(spec_robot, spec, gravity)
    loaded = params if isinstance(params, IdentifiedModel) else IdentifiedModel.load(params)
    name = load_robot(robot, motors=motors).name
    if loaded.robot_name != name:
        raise JointMismatchError(f"{params}: parameters were fitted on robot {loaded.robot_name!r}, not "
                                 f"{name!r}; give the params.json of this robot")
    spec_robot = load_robot(robot, motors=motors, joints=list(loaded.joints), locked=loaded.locked_rad())
    gravity = GravityCompensation.identified(loaded, spec_robot)
    return run_reach(spec_robot, spec, gravity)
