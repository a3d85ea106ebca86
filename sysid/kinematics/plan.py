"""Reach plans: joint references, one per control period, that take the tool to a target.

Two ways, both sampled at the control period ``dt`` (8 ms in seed 001):

* ``cartesian`` — the report's pace generator (§2.1.2, Fig. 3.1): the tool follows a
  straight minimum-jerk path (:func:`~sysid.kinematics.minjerk_step` per axis, eq. 2.11)
  and the joints follow by differential IK (eq. 2.12) with the damped inverse and joint
  limits. A closed-loop term ``k·(p_desired − p(θ))`` pulls back the drift of the Euler
  integration — the "extra function to dampen the errors in the traces" the report added
  after its Fig. 3.12.
* ``joint`` — what the report could have used as well: solve the IK once for the target,
  then move every joint along its own minimum-jerk profile from the start to that solution
  (smooth in joint space, exact at the end, the tool path is not straight).

After the move both plans hold the target for ``hold_s``. The whole plan is computed
before the run, so at run time no block waits for another: the reference of tick k is
ready at tick k (the report lost one sample per tick to communication between blocks).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sysid.errors import InputError, LimitViolationError, UnreachableTargetError
from sysid.kinematics.chain import ArmChain, end_effector_position
from sysid.kinematics.ik import IKSettings, differential_ik_step, solve_ik
from sysid.kinematics.minjerk import minjerk_profile, minjerk_step

__all__ = ["PLAN_METHODS", "ReachPlan", "plan_reach"]

#: Plan methods of :func:`plan_reach`.
PLAN_METHODS: tuple[str, ...] = ("cartesian", "joint")


@dataclass(frozen=True, eq=False)
class ReachPlan:
    """Joint references of a reach, one row per control period.

    Attributes:
        method: ``"cartesian"`` or ``"joint"``.
        joints: names of the arm's joints, the columns of q.
        t: (N,) times [s], starting at 0, step ``dt``.
        q: (N, n) reference angles [rad]. dq: (N, n) [rad/s]. ddq: (N, n) [rad/s²].
        p_ref: (N, 3) tool position the plan asks for [m], global frame: the minimum-jerk
            path (cartesian) or the forward kinematics of q (joint).
        target: (3,) the target [m]. tmove: duration of the move [s]. dt: control period [s].
        q_goal: (n,) the IK solution at the target [rad].

    Raises:
        InputError: arrays of inconsistent shapes or non-finite values.
    """

    method: str
    joints: tuple[str, ...]
    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    p_ref: np.ndarray
    target: np.ndarray
    tmove: float
    dt: float
    q_goal: np.ndarray

    def __post_init__(self) -> None:
        n_s, n = len(self.t), len(self.joints)
        shapes = {"q": (n_s, n), "dq": (n_s, n), "ddq": (n_s, n), "p_ref": (n_s, 3), "target": (3,), "q_goal": (n,)}
        for name, shape in shapes.items():
            arr = np.array(getattr(self, name), dtype=float)
            if arr.shape != shape or not np.isfinite(arr).all():
                raise InputError(f"reach plan {name}: expected finite values of shape {shape}, got {arr.shape}")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        if self.method not in PLAN_METHODS:
            raise InputError(f"reach plan method: expected one of {list(PLAN_METHODS)}, got {self.method!r}")

    @property
    def n_ticks(self) -> int:
        """Number of control periods N."""
        return len(self.t)

    def peak_velocity(self) -> np.ndarray:
        """(n,) largest |dq| of each joint [rad/s]."""
        return np.abs(self.dq).max(axis=0)


def _check(chain: ArmChain, q0: np.ndarray, target: np.ndarray, tmove: float, hold_s: float, dt: float):
    if not (math.isfinite(dt) and 0.0 < dt <= 0.1):
        raise InputError(f"reach: expected a control period 0 < dt <= 0.1 s, got {dt!r}; the report's is 0.008")
    if not (math.isfinite(tmove) and tmove >= 2 * dt):
        raise InputError(f"reach: expected a move duration tmove >= 2 dt = {2 * dt:g} s, got {tmove!r}; use e.g. 2")
    if not (math.isfinite(hold_s) and hold_s >= 0.0):
        raise InputError(f"reach: expected a hold time >= 0 s after the move, got {hold_s!r}")
    q0 = chain.check_q(q0)
    if q0.ndim != 1 or (q0 < chain.lower - 1e-9).any() or (q0 > chain.upper + 1e-9).any():
        raise LimitViolationError(f"reach: start pose {np.degrees(q0).round(2).tolist()} deg is outside the {chain.name} "
                         f"arm's joint limits; give a start within them")
    target = np.asarray(target, dtype=float).reshape(-1)
    if target.shape != (3,) or not np.isfinite(target).all():
        raise InputError(f"reach target: expected 3 finite coordinates X Y Z [m], got {target.tolist()}")
    return chain.clip(q0), target, int(round((tmove + hold_s) / dt)) + 1


def plan_reach(
    chain: ArmChain, q0: np.ndarray, target: np.ndarray, *, tmove: float = 2.0, hold_s: float = 2.0,
    dt: float = 0.008, method: str = "cartesian", ik: IKSettings | None = None, clik_gain: float = 50.0,
    plan_tolerance_m: float = 1e-4,
) -> ReachPlan:
    """Plan a reach from rest at ``q0`` to ``target`` (see the module docstring).

    Args:
        chain: the arm.
        q0: (n,) start angles [rad], within the limits.
        target: (3,) tool target [m], global frame.
        tmove: duration of the move [s] (the report's ``tmove``).
        hold_s: time the plan holds the target after the move [s].
        dt: control period [s].
        method: ``"cartesian"`` or ``"joint"``.
        ik: IK settings (damping, tolerance); defaults when None.
        clik_gain: closed-loop gain of the cartesian plan [1/s], with ``clik_gain·dt <= 1``.
        plan_tolerance_m: largest distance of the plan's last pose from the target [m].

    Returns:
        The :class:`ReachPlan`.

    Raises:
        UnreachableTargetError: the target is out of reach, or the straight path leaves the
            workspace so that the cartesian plan cannot end at the target.
        InputError: bad times, start pose or method.
    """
    if method not in PLAN_METHODS:
        raise InputError(f"reach plan: expected --plan {' or '.join(PLAN_METHODS)}, got {method!r}")
    q0, target, n_ticks = _check(chain, q0, target, tmove, hold_s, dt)
    if not (math.isfinite(clik_gain) and 0.0 <= clik_gain * dt <= 1.0):
        raise InputError(f"reach plan: expected 0 <= clik_gain·dt <= 1, got {clik_gain!r}·{dt!r}")
    ik = ik or IKSettings()
    goal = solve_ik(chain, target, q0, ik)  # raises when out of reach
    t = np.arange(n_ticks) * dt
    if method == "joint":
        q, dq, ddq = minjerk_profile(q0, goal.q, tmove, t)
        p_ref = end_effector_position(chain, q)
    else:
        q = np.empty((n_ticks, chain.dof))
        p_ref = np.empty((n_ticks, 3))
        q[0] = q0
        p_ref[0] = end_effector_position(chain, q0)
        pd, pdd, left = np.zeros(3), np.zeros(3), float(tmove)
        for k in range(n_ticks - 1):
            p_ref[k + 1], pd, pdd, left = minjerk_step(p_ref[k], pd, pdd, target, left, dt)
            error = p_ref[k] - end_effector_position(chain, q[k])
            q[k + 1] = differential_ik_step(chain, q[k], (p_ref[k + 1] - p_ref[k]) / dt, dt, ik,
                                            correction=clik_gain * error)
        miss = float(np.linalg.norm(end_effector_position(chain, q[-1]) - target))
        if miss > plan_tolerance_m:
            raise UnreachableTargetError(
                f"the straight path to the target leaves the {chain.name} arm's workspace or limits (the plan ends "
                f"{1e3 * miss:.1f} mm away); use --plan joint, or a longer --hold"
            )
        dq = np.gradient(q, dt, axis=0)
        ddq = np.gradient(dq, dt, axis=0)
    return ReachPlan(method=method, joints=chain.joints, t=t, q=q, dq=dq, ddq=ddq, p_ref=p_ref, target=target,
                     tmove=float(tmove), dt=float(dt), q_goal=goal.q if method == "joint" else q[-1])
