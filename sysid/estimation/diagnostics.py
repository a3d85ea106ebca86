"""Data diagnostics before a fit: what the training logs can and cannot tell.

Gathered while the training blocks stream past (:class:`LogStats`, one pass, bounded memory) and
judged by :func:`diagnose`; each finding is a named warning saying its consequence, or a
refusal (:class:`sysid.errors.InputError`, exit 2) where the fit cannot be meaningful:

* ``one-way``: a joint's velocity keeps one sign (below :data:`MOVE_VELOCITY` the other way on
  fewer than 1 % of samples): Coulomb friction is then a constant, not separable from the
  offset (nor, on a vertical axis, from gravity);
* ``slow``: a joint never exceeds :data:`FRICTION_VELOCITY_FACTOR` × the Coulomb shape's
  velocity scale: viscous and Coulomb friction are not separable;
* ``still``: an identified joint's position spans less than :data:`STILL_RANGE`: its
  parameters come from the prior alone;
* ``constant-torque`` (refusal): an identified joint's torque is constant in a file (a dead or
  unconnected sensor: all zeros, say): fitting it would fit the sensor's silence;
* ``locked-moves``: a joint the model locks moves by more than :data:`STILL_RANGE` in the log:
  the model is wrong wherever it does;
* ``limits``: a file's measured motion left the joint limits
  (:func:`sysid.model.motion_limits.motion_violations`): a run that went wrong.

After the fit, :func:`implausible_warnings` names the links whose identified mass or inertia is
implausible against the nominal (:mod:`sysid.model.plausibility`).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np

from sysid.errors import InputError
from sysid.model.motion_limits import motion_violations
from sysid.regressor.friction import TERM_BY_NAME

__all__ = ["LogStats", "diagnose", "implausible_warnings", "one_way_joints", "still_joints",
           "ONE_WAY_FRACTION", "MOVE_VELOCITY", "STILL_RANGE",
           "FRICTION_VELOCITY_FACTOR"]

#: |q̇| [rad/s] above which a sample counts as moving in its direction.
MOVE_VELOCITY: float = 0.05
#: Fraction of samples moving the other way below which a joint counts as moving one way only.
ONE_WAY_FRACTION: float = 0.01
#: Position span [rad] below which a joint counts as still.
STILL_RANGE: float = 0.02
#: Viscous and Coulomb separate only when |q̇| reaches this many Coulomb velocity scales.
FRICTION_VELOCITY_FACTOR: float = 4.0


@dataclass
class LogStats:
    """Per-column running statistics of one log (every column of the dataset, not only the
    identified joints).

    Attributes:
        where: the file.
        names: column names.
    """

    where: str
    names: tuple[str, ...] = ()
    n: int = 0
    pos: np.ndarray = field(default=None)  # type: ignore[assignment]
    neg: np.ndarray = field(default=None)  # type: ignore[assignment]
    vmax: np.ndarray = field(default=None)  # type: ignore[assignment]
    qmin: np.ndarray = field(default=None)  # type: ignore[assignment]
    qmax: np.ndarray = field(default=None)  # type: ignore[assignment]
    tmin: np.ndarray = field(default=None)  # type: ignore[assignment]
    tmax: np.ndarray = field(default=None)  # type: ignore[assignment]

    def watch(self, blocks: Iterable) -> Iterator:
        """Pass the blocks through, updating the statistics."""
        for block in blocks:
            self.update(block)
            yield block

    def update(self, block) -> None:
        """Add one block (a :class:`sysid.dataset.Dataset`)."""
        if block.n_samples == 0:
            return
        dq, q, tau = np.asarray(block.dq), np.asarray(block.q), np.asarray(block.tau)
        if self.pos is None:
            k = len(block.names)
            self.names = tuple(block.names)
            self.pos, self.neg, self.vmax = np.zeros(k), np.zeros(k), np.zeros(k)
            self.qmin, self.qmax = np.full(k, np.inf), np.full(k, -np.inf)
            self.tmin, self.tmax = np.full(k, np.inf), np.full(k, -np.inf)
        self.n += block.n_samples
        self.pos += np.sum(dq > MOVE_VELOCITY, axis=0)
        self.neg += np.sum(dq < -MOVE_VELOCITY, axis=0)
        self.vmax = np.maximum(self.vmax, np.max(np.abs(dq), axis=0))
        self.qmin, self.qmax = np.minimum(self.qmin, q.min(axis=0)), np.maximum(self.qmax, q.max(axis=0))
        self.tmin, self.tmax = np.minimum(self.tmin, tau.min(axis=0)), np.maximum(self.tmax, tau.max(axis=0))


    def merge(self, other: LogStats) -> None:
        """Add the statistics of ``other``, gathered on another part of the same log (the same columns)."""
        if other.pos is None:
            return
        if self.pos is None:
            self.names, self.n = other.names, other.n
            self.pos, self.neg, self.vmax = other.pos.copy(), other.neg.copy(), other.vmax.copy()
            self.qmin, self.qmax, self.tmin, self.tmax = (x.copy() for x in (other.qmin, other.qmax, other.tmin,
                                                                              other.tmax))
            return
        if other.names != self.names:
            raise InputError(f"{self.where}: a part of the log holds columns {list(other.names)}, another "
                             f"{list(self.names)}; the file is inconsistent, re-record or re-import it")
        self.n += other.n
        self.pos, self.neg = self.pos + other.pos, self.neg + other.neg
        self.vmax = np.maximum(self.vmax, other.vmax)
        self.qmin, self.qmax = np.minimum(self.qmin, other.qmin), np.maximum(self.qmax, other.qmax)
        self.tmin, self.tmax = np.minimum(self.tmin, other.tmin), np.maximum(self.tmax, other.tmax)


def _combined(stats: Sequence[LogStats], joint: str) -> tuple[float, float, float, float, float]:
    n = pos = neg = vmax = 0.0
    span = 0.0
    for s in stats:
        if s.pos is None or joint not in s.names:
            continue
        j = s.names.index(joint)
        n, pos, neg = n + s.n, pos + s.pos[j], neg + s.neg[j]
        vmax = max(vmax, float(s.vmax[j]))
        span = max(span, float(s.qmax[j] - s.qmin[j]))
    return n, pos, neg, vmax, span


def one_way_joints(stats: Sequence[LogStats], joints: Sequence[str]) -> set[str]:
    """The joints that move in one direction only in the training data (the ``one-way`` warning's test)."""
    out = set()
    for joint in joints:
        n, pos, neg, _, _ = _combined(stats, joint)
        if n and min(pos, neg) < ONE_WAY_FRACTION * n:
            out.add(joint)
    return out


def still_joints(stats: Sequence[LogStats], joints: Sequence[str]) -> set[str]:
    """The joints whose position spans less than :data:`STILL_RANGE` in the training data (the ``still`` warning's test)."""
    out = set()
    for joint in joints:
        n, _, _, _, span = _combined(stats, joint)
        if n and span < STILL_RANGE:
            out.add(joint)
    return out


def _outside_limits(stats: Sequence[LogStats], robot) -> list[str]:
    """``limits:`` warnings: a training file whose measured motion left the joint limits."""
    out: list[str] = []
    limits = getattr(robot, "limits", None)
    for s in stats if limits is not None else ():
        if s.pos is None:
            continue
        idx = [(j, s.names.index(j), lim) for j, lim in zip(robot.joints, limits) if j in s.names]
        lines = motion_violations([j for j, _, _ in idx], [lim for _, _, lim in idx],
                                  np.array([s.qmin[k] for _, k, _ in idx]), np.array([s.qmax[k] for _, k, _ in idx]),
                                  np.array([s.vmax[k] for _, k, _ in idx]))
        if lines:
            out.append(f"limits: {s.where}: the measured motion left the joint limits ({'; '.join(lines)}): a run "
                       "that went wrong (an external torque, a payload, a controller that could not track); drop it "
                       "or record it again")
    return out


def diagnose(stats: Sequence[LogStats], robot, friction) -> list[str]:
    """Named warnings about the training logs; raises for data no fit can use.

    Args:
        stats: one :class:`LogStats` per training file.
        robot: the :class:`sysid.model.RobotSpec` fitted.
        friction: its :class:`sysid.regressor.friction.FrictionModel`.

    Raises:
        InputError: an identified joint's torque is constant in a training file.
    """
    warnings: list[str] = []
    for s in stats:
        if s.pos is None:
            continue
        for j, joint in enumerate(robot.joints):
            if joint in s.names:
                k = s.names.index(joint)
                if s.tmax[k] - s.tmin[k] <= 1e-9 * max(1.0, abs(s.tmax[k])):
                    raise InputError(
                        f"{s.where}: the torque of {joint} is constant ({s.tmin[k]:.6g} N·m over {s.n} samples): "
                        "a dead or unconnected sensor; drop this file from the fit or record the torque")
    warnings.extend(_outside_limits(stats, robot))
    for i, joint in enumerate(robot.joints):
        n, pos, neg, vmax, span = _combined(stats, joint)
        if n == 0:
            continue
        terms = friction.terms[i]
        if span < STILL_RANGE:
            warnings.append(f"still: {joint} moves {span:.3g} rad in the training data: its parameters come from "
                            "the prior alone")
            continue
        if min(pos, neg) < ONE_WAY_FRACTION * n:
            way = "positive" if pos > neg else "negative"
            unseen = [f"{TERM_BY_NAME[t].label} ({t})" for t in terms
                      if TERM_BY_NAME[t].direction == (-1 if pos > neg else 1)]
            names = (f"Coulomb and offset of {joint} are not separable" if "fo" in terms else
                     f"{' and '.join(unseen)} of {joint} is not identifiable from these data" if unseen
                     else f"Coulomb friction and a constant torque of {joint} are not separable")
            warnings.append(
                f"one-way: {joint} moves in the {way} direction only (|q̇| > {MOVE_VELOCITY} rad/s the other way on "
                f"{100 * min(pos, neg) / n:.1f} % of samples): {names}; record motion both ways")
        eps = friction.coulomb_eps
        if "fc" in terms and "fv" in terms and eps > 0 and vmax < FRICTION_VELOCITY_FACTOR * eps:
            warnings.append(f"slow: {joint} never exceeds {vmax:.3g} rad/s (< {FRICTION_VELOCITY_FACTOR:g} x the "
                            f"Coulomb scale {eps:g} rad/s): its viscous and Coulomb friction are not separable")
    for name, angle in getattr(robot, "locked", {}).items():
        moved = max((float(s.qmax[s.names.index(name)] - s.qmin[s.names.index(name)])
                     for s in stats if s.pos is not None and name in s.names), default=0.0)
        if moved > STILL_RANGE:
            warnings.append(f"locked-moves: {name} is locked at {angle:.3g} rad in the model but moves {moved:.3g} rad "
                            "in the training data: the model is wrong wherever it moves; identify it (--joints) "
                            "or hold it still")
    return warnings


def implausible_warnings(result) -> list[str]:
    """``implausible:`` warnings of a :class:`sysid.estimation.fit.FitResult`: identified links more
    than :data:`sysid.model.plausibility.FACTOR` times off their nominal mass or inertia (the rule
    ``sysid check`` applies to the export)."""
    from sysid.model.plausibility import FACTOR, implausible_links, link_masses

    reg = result.regressor
    links = list(reg.robot.link_names)
    lines = implausible_links(links, link_masses(links, reg.names, result.phi),
                              link_masses(links, reg.names, reg.nominal()))
    return [f"implausible: {line} (more than {FACTOR:g}x off: a unit mistake in the logs, mA as A or N·mm as N·m, "
            "a wrong motors file, or a payload the URDF lacks?); sysid check of the export fails unless "
            "--allow-implausible" for line in lines]
