"""Checking a trajectory against a robot's position, velocity, acceleration and torque limits.

The torque is the nominal model's inverse dynamics including friction and the known
armature: :meth:`sysid.regressor.Regressor.torque` with the nominal parameters, i.e. what the
motors must deliver to follow the trajectory if the model is right. A violation is reported
once per contiguous run of offending samples, at its worst sample, so a refusal lists what a
person can act on rather than thousands of samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sysid.errors import InputError, JointMismatchError
from sysid.model.trajectory import Trajectory
from sysid.model.robot import RobotSpec
from sysid.regressor.friction import TERM_BY_NAME, JointSamples
from sysid.regressor.regressor import Regressor

__all__ = ["Violation", "LimitReport", "check_limits", "nominal_torque", "nominal_torque_at", "nominal_torque_partials", "QUANTITIES"]

#: The checked quantities and their units.
QUANTITIES: dict[str, str] = {"position": "rad", "velocity": "rad/s", "acceleration": "rad/s^2", "torque": "N·m"}


@dataclass(frozen=True)
class Violation:
    """One contiguous stretch of samples beyond a limit, reported at its worst sample.

    Attributes:
        joint: joint name.
        quantity: one of :data:`QUANTITIES`.
        time: time of the worst sample [s].
        value: the value there (SI unit of the quantity).
        limit: the bound it crosses (the lower or upper position limit, or ± the magnitude limit).
        n_samples: how many consecutive samples are beyond the limit.
    """

    joint: str
    quantity: str
    time: float
    value: float
    limit: float
    n_samples: int = 1

    def __post_init__(self) -> None:
        if self.quantity not in QUANTITIES:
            raise InputError(f"quantity must be one of {list(QUANTITIES)}, got {self.quantity!r}")

    def line(self) -> str:
        """One line: joint, quantity, value, time, limit."""
        unit = QUANTITIES[self.quantity]
        if self.quantity == "position":
            side = "upper" if self.value > self.limit else "lower"
            return (f"{self.joint}: position {self.value:.6g} rad ({math.degrees(self.value):.2f} deg) at "
                    f"t={self.time:.3f} s, {side} limit {self.limit:.6g} rad ({math.degrees(self.limit):.2f} deg) "
                    f"({self.n_samples} samples)")
        return (f"{self.joint}: {self.quantity} {self.value:.6g} {unit} at t={self.time:.3f} s, "
                f"limit ±{abs(self.limit):.6g} {unit} ({self.n_samples} samples)")


@dataclass(frozen=True)
class LimitReport:
    """Peaks of a trajectory against a robot's limits.

    Attributes:
        joints: joint names.
        peaks: per joint ``{q_min, q_max, dq, ddq, tau}``: extreme position [rad] and peak
            magnitudes of velocity [rad/s], acceleration [rad/s²] and nominal torque [N·m].
        limits: per joint ``{lower, upper, velocity, acceleration, torque}`` (inf: unlimited).
        violations: every violation found, sorted by joint order, quantity, time.
    """

    joints: tuple[str, ...]
    peaks: dict[str, dict[str, float]]
    limits: dict[str, dict[str, float]]
    violations: tuple[Violation, ...]

    def __post_init__(self) -> None:
        if set(self.peaks) != set(self.joints) or set(self.limits) != set(self.joints):
            raise InputError("limit report: peaks and limits must be given for every joint")

    @property
    def ok(self) -> bool:
        """True when nothing exceeds a limit."""
        return not self.violations

    def lines(self) -> list[str]:
        """One line per violation."""
        return [v.line() for v in self.violations]

    def usage(self) -> dict[str, dict[str, float]]:
        """Per joint, each peak as a fraction of its limit (position: of the half range about its centre)."""
        out = {}
        for j in self.joints:
            p, lim = self.peaks[j], self.limits[j]
            centre, half = 0.5 * (lim["upper"] + lim["lower"]), 0.5 * (lim["upper"] - lim["lower"])
            pos = max(abs(p["q_max"] - centre), abs(p["q_min"] - centre)) / half if math.isfinite(half) else 0.0
            out[j] = {"position": pos, "velocity": p["dq"] / lim["velocity"],
                      "acceleration": p["ddq"] / lim["acceleration"], "torque": p["tau"] / lim["torque"]}
        return out

    def to_dict(self) -> dict:
        """JSON-friendly: peaks, limits, usage fractions, violations as lines and records."""
        return {"ok": self.ok, "peaks": self.peaks, "limits": self.limits, "usage": self.usage(),
                "violations": [{"joint": v.joint, "quantity": v.quantity, "time": v.time, "value": v.value,
                                "limit": v.limit, "n_samples": v.n_samples, "line": v.line()}
                               for v in self.violations]}


def nominal_torque(robot: RobotSpec, trajectory: Trajectory, regressor: Regressor | None = None) -> np.ndarray:
    """Inverse dynamics of the nominal model with friction and armature [N·m], shape (M, n)."""
    return nominal_torque_at(robot, trajectory, slice(None), regressor)


def nominal_torque_at(robot: RobotSpec, trajectory: Trajectory, rows: np.ndarray | slice,
                      regressor: Regressor | None = None) -> np.ndarray:
    """:func:`nominal_torque` at the samples ``rows`` only [N·m], shape (len(rows), n)."""
    if tuple(trajectory.joints) != tuple(robot.joints):
        raise JointMismatchError(f"trajectory joints {list(trajectory.joints)} differ from the robot's {list(robot.joints)}")
    reg = regressor or Regressor(robot)
    return reg.torque(trajectory.q[rows], trajectory.dq[rows], trajectory.ddq[rows], reg.nominal())


def nominal_torque_partials(regressor: Regressor, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray
                            ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The nominal torque and its exact partial derivatives, sample by sample.

    ``τ = RNEA(q, q̇, q̈)`` (armature included) plus the nominal friction terms, which is
    ``Regressor.torque`` with the nominal parameters; the partials are pinocchio's analytic
    RNEA derivatives plus the friction terms' derivatives (``fv + fc·s'(q̇)`` on the diagonal).

    Args:
        regressor: the regressor (its robot and friction model, nominal values).
        q, dq, ddq: (M, n) positions [rad], velocities [rad/s], accelerations [rad/s²].

    Returns:
        τ (M, n) [N·m], then ∂τ/∂q, ∂τ/∂q̇, ∂τ/∂q̈, each (M, n, n) with entry [k, i, j] the
        derivative of τ_i with respect to joint j at sample k.
    """
    import pinocchio as pin

    model = regressor.robot.model
    data = model.createData()
    m, n = np.shape(q)
    tau, jq, jv, ja = np.empty((m, n)), np.empty((m, n, n)), np.empty((m, n, n)), np.empty((m, n, n))
    for k in range(m):
        pin.computeRNEADerivatives(model, data, q[k], dq[k], ddq[k])
        tau[k] = data.tau
        jq[k], jv[k] = data.dtau_dq, data.dtau_dv
        upper = np.triu(data.M)  # pinocchio fills the upper triangle of dτ/dq̈ = M(q) + armature
        ja[k] = upper + np.triu(upper, 1).T
    phi = regressor.nominal()[regressor.n_inertial:]
    model = regressor.friction
    gravity, dgravity = None, None
    if model.needs_gravity:  # load-dependent Coulomb: the nominal g(q) and dg/dq (M, n, n)
        gravity = regressor.nominal_gravity(q)
        dgravity = np.array([regressor.nominal_gravity.jacobian(row) for row in q])
    col = 0
    for i, terms in enumerate(model.terms):
        x = JointSamples(dq[:, i], ddq[:, i], None if gravity is None else gravity[:, i])
        for name in terms:
            value = phi[col]
            col += 1
            term = TERM_BY_NAME[name]
            if term.in_mass_matrix:  # the armature is already in pinocchio's RNEA (model.armature)
                continue
            tau[:, i] += value * term.column(np, x, model)
            jv[:, i, i] += term.force_slope(value, x, model)
            if term.needs_gravity:
                jq[:, i, :] += term.gravity_slope(value, x, model)[:, None] * dgravity[:, i, :]
    return tau, jq, jv, ja


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(start, stop) index pairs of the True runs of a boolean vector."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    return list(zip(edges[::2], edges[1::2]))


def check_limits(robot: RobotSpec, trajectory: Trajectory, regressor: Regressor | None = None,
                 tolerance: float = 1e-9, torque_rows: np.ndarray | None = None) -> LimitReport:
    """Compare a trajectory with the robot's limits.

    Args:
        robot: the robot; its identified joints must be the trajectory's, in order.
        trajectory: the samples to check.
        regressor: the regressor whose nominal parameters give the torque (default: viscous +
            Coulomb friction, as :class:`Regressor` builds it).
        tolerance: relative slack before a sample counts as beyond a limit (round-off).
        torque_rows: the samples whose nominal torque is checked (a design's check grid,
            :func:`sysid.excitation.window.check_rows`; a torque violation's ``n_samples``
            counts them); None: every sample. Positions, velocities and accelerations are
            checked at every sample either way.

    Returns:
        The report: peaks, limits and one :class:`Violation` per run of offending samples.
    """
    rows = slice(None) if torque_rows is None else np.asarray(torque_rows)
    sampled = trajectory.t[rows]
    tau = nominal_torque_at(robot, trajectory, rows, regressor)
    lim = robot.limit_arrays()
    t = trajectory.t
    violations: list[Violation] = []
    peaks, limits = {}, {}
    for i, joint in enumerate(trajectory.joints):
        q, dq, ddq, tq = trajectory.q[:, i], trajectory.dq[:, i], trajectory.ddq[:, i], tau[:, i]
        peaks[joint] = {"q_min": float(q.min()), "q_max": float(q.max()), "dq": float(np.abs(dq).max()),
                        "ddq": float(np.abs(ddq).max()), "tau": float(np.abs(tq).max())}
        limits[joint] = {k: float(lim[k][i]) for k in ("lower", "upper", "velocity", "acceleration", "torque")}
        span = lim["upper"][i] - lim["lower"][i]
        slack = tolerance * (span if math.isfinite(span) else 1.0)
        # (quantity, values, signed badness per sample: > 0 beyond the bound, bound per sample, slack, times)
        checks = [("position", q, q - lim["upper"][i], np.full_like(q, lim["upper"][i]), slack, t),
                  ("position", q, lim["lower"][i] - q, np.full_like(q, lim["lower"][i]), slack, t)]
        for name, values, key, times in (("velocity", dq, "velocity", t), ("acceleration", ddq, "acceleration", t),
                                         ("torque", tq, "torque", sampled)):
            bound = lim[key][i]
            checks.append((name, values, np.abs(values) - bound, np.copysign(bound, values), tolerance * bound, times))
        for name, values, excess, bound, allowed, times in checks:
            for start, stop in _runs(excess > allowed):
                k = start + int(np.argmax(excess[start:stop]))
                violations.append(Violation(joint, name, float(times[k]), float(values[k]), float(bound[k]),
                                            int(stop - start)))
    order = {j: i for i, j in enumerate(trajectory.joints)}
    quantity = {q: i for i, q in enumerate(QUANTITIES)}
    violations.sort(key=lambda v: (order[v.joint], quantity[v.quantity], v.time))
    return LimitReport(tuple(trajectory.joints), peaks, limits, tuple(violations))
