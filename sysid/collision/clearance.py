"""Clearance along a trajectory: the minimum distance between checked pairs, sampled and bounded between samples.

:func:`check_clearance` evaluates every checked pair (:mod:`sysid.collision.geometry`) at every
sample of a trajectory (the control rate it is written at) and then makes sure nothing
happens *between* samples: over an interval of length h the distance of pair p cannot change
by more than ``Δ_p = Σ_j R[p, j] · h (max(|q̇_j|) + h/2 · max(|q̈_j|))`` (the rate bound of
:class:`sysid.collision.gradient.ClearanceModel`, the joint speeds at the interval's ends
extended to first order by the accelerations), so its minimum there is at least
``(d_k + d_k+1 − Δ_p)/2``. An interval where that bound falls below the threshold is refined
(cubic Hermite interpolation of q from q and q̇ at its ends, up to 32 sub-samples); a
sub-sample below the threshold is a violation "between samples", and an interval the
refinement still cannot clear is reported as one too (with the bound as its distance).

A violation is reported once per contiguous run of offending samples, at its worst sample,
like the joint-limit check: time, pair, distance. Pairs with an intended-contact environment
shape (the hug's body) are reported as contacts, never as violations.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from sysid.collision.geometry import CollisionGeometry
from sysid.collision.gradient import ClearanceModel
from sysid.errors import InputError, LimitViolationError

__all__ = ["ClearanceReport", "ClearanceViolation", "check_clearance", "clearance_refusal", "true_runs", "MAX_REFINE"]

#: Sub-samples per refined interval, at most.
MAX_REFINE: int = 32


@dataclass(frozen=True)
class ClearanceViolation:
    """One run of samples closer than the threshold, at its worst sample.

    Attributes:
        pair: ``"shape_a | shape_b"``.
        time: time of the worst sample [s].
        distance: signed distance there [m] (negative: penetration depth).
        threshold: the clearance required [m].
        n_samples: consecutive offending samples (0: between two samples).
    """

    pair: str
    time: float
    distance: float
    threshold: float
    n_samples: int = 1

    def line(self) -> str:
        """One line: pair, distance (or depth), time, threshold."""
        what = (f"penetration {-self.distance * 1000:.1f} mm" if self.distance < 0
                else f"distance {self.distance * 1000:.1f} mm")
        where = "between samples near" if self.n_samples == 0 else "at"
        need = "contact" if self.threshold == 0 else f"clearance needed {self.threshold * 1000:.1f} mm"
        return f"{self.pair}: {what} {where} t={self.time:.3f} s ({need}; {self.n_samples} samples)"


@dataclass(frozen=True, eq=False)
class ClearanceReport:
    """Clearance of a trajectory.

    Attributes:
        pairs: names of the checked pairs (P,).
        t: sample times (M,) [s].
        distances: (M, P) signed distances [m].
        threshold: clearance required [m].
        violations: one per run of samples (or refined interval) below the threshold, non-intended pairs.
        contacts: the same for intended-contact pairs (reported, not refused).
        intended: (P,) True for intended-contact pairs.
        refined_intervals: intervals the rate bound sent to refinement.
        source: where the shapes came from.
        unchecked: ``"link/element: reason"`` of every collision element not checked (never "ok").
        n_shapes: robot and environment shapes the pairs were drawn from.
        n_mesh_hulls: how many of them are convex hulls of mesh files.
    """

    pairs: tuple[str, ...]
    t: np.ndarray = field(repr=False)
    distances: np.ndarray = field(repr=False)
    threshold: float
    violations: tuple[ClearanceViolation, ...]
    contacts: tuple[ClearanceViolation, ...] = ()
    intended: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool), repr=False)
    refined_intervals: int = 0
    source: str = ""
    unchecked: tuple[str, ...] = ()
    n_shapes: int = 0
    n_mesh_hulls: int = 0

    def __post_init__(self) -> None:
        if self.distances.shape != (self.t.size, len(self.pairs)):
            raise InputError(f"clearance report: distances must be (M, P) = ({self.t.size}, {len(self.pairs)})")

    @property
    def collides(self) -> bool:
        """True when a checked (non-intended) pair touches or penetrates (signed distance < 0)."""
        return any(v.distance < 0 for v in self.violations)

    @property
    def status(self) -> str:
        """One word: ``collision`` (a pair in contact), ``missed`` (closer than the threshold),
        ``unchecked`` (no shape checked at all), ``partial`` (clear, but some elements not
        checked) or ``ok`` (every element checked, every pair at least the threshold apart)."""
        if self.collides:
            return "collision"
        if self.violations:
            return "missed"
        if not self.n_shapes or (self.unchecked and not self.pairs):
            return "unchecked"
        return "partial" if self.unchecked else "ok"

    @property
    def ok(self) -> bool:
        """True only when every element was checked and no checked pair comes closer than the threshold."""
        return self.status == "ok"

    def verdict(self) -> str:
        """The status for a summary line, with its threshold and what was not checked."""
        need = "no contact required" if self.threshold == 0 else f"{self.threshold * 1000:.0f} mm required"
        missing = f"{len(self.unchecked)} collision element(s) NOT checked"
        return {"collision": f"{len(self.violations)} collision(s)",
                "missed": f"MISSED: {len(self.violations)} run(s) closer than {need}",
                "unchecked": f"NOT CHECKED ({missing if self.unchecked else 'no collision geometry'})",
                "partial": f"clear of {need} on the checked pairs, but {missing}",
                "ok": f"ok ({need}, every element checked)"}[self.status]

    def _checked(self) -> np.ndarray:
        return ~self.intended if self.intended.size else np.ones(len(self.pairs), dtype=bool)

    @property
    def min_clearance(self) -> float:
        """Smallest distance of a non-intended pair over the samples [m] (inf with no pair)."""
        d = self.distances[:, self._checked()]
        return float(d.min()) if d.size else math.inf

    @property
    def closest(self) -> tuple[str | None, float]:
        """(pair, time [s]) of :attr:`min_clearance`."""
        mask = self._checked()
        d = self.distances[:, mask]
        if not d.size:
            return None, math.nan
        k, p = np.unravel_index(int(np.argmin(d)), d.shape)
        return str(np.array(self.pairs)[mask][p]), float(self.t[k])

    def per_pair_min(self) -> dict[str, float]:
        """Minimum distance of every pair over the trajectory [m]."""
        return {name: float(v) for name, v in zip(self.pairs, self.distances.min(axis=0))} if self.t.size else {}

    def lines(self) -> list[str]:
        """One line per violation."""
        return [v.line() for v in self.violations]

    def to_dict(self, series: bool = False) -> dict:
        """JSON-friendly; with ``series`` also the per-pair minimum over time of the closest pairs."""
        pair, when = self.closest
        out = {"ok": self.ok, "status": self.status, "threshold_m": self.threshold,
               "min_clearance_m": self.min_clearance, "n_unchecked": len(self.unchecked),
               "unchecked": list(self.unchecked), "n_shapes": self.n_shapes, "n_mesh_hulls": self.n_mesh_hulls,
               "min_clearance_pair": pair, "min_clearance_time_s": when, "n_pairs": len(self.pairs),
               "source": self.source, "refined_intervals": self.refined_intervals,
               "per_pair_min_m": self.per_pair_min(),
               "violations": [_record(v) for v in self.violations], "contacts": [_record(v) for v in self.contacts]}
        if series:
            order = np.argsort(self.distances.min(axis=0))[:8] if self.t.size else []
            out["closest_pairs_series"] = {"t": self.t.tolist(),
                                           "pairs": {self.pairs[p]: self.distances[:, p].tolist() for p in order}}
        return out


def _record(v: ClearanceViolation) -> dict:
    return {"pair": v.pair, "time": v.time, "distance_m": v.distance, "threshold_m": v.threshold,
            "n_samples": v.n_samples, "line": v.line()}


def true_runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(start, stop) index pairs of the runs of True in a boolean vector."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    return list(zip(edges[::2], edges[1::2]))


def _hermite(q0: np.ndarray, q1: np.ndarray, v0: np.ndarray, v1: np.ndarray, h: float, s: np.ndarray) -> np.ndarray:
    """Cubic Hermite positions (S, n) at fractions s (S,) of an interval of length h."""
    s = s[:, None]
    h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
    return h00 * q0 + h10 * h * v0 + h01 * q1 + h11 * h * v1


def check_clearance(geometry: CollisionGeometry, t: np.ndarray, q: np.ndarray, dq: np.ndarray | None = None,
                    ddq: np.ndarray | None = None, threshold: float = 0.0,
                    model: ClearanceModel | None = None) -> ClearanceReport:
    """Clearance of a trajectory of the robot's identified joints.

    Args:
        geometry: shapes and pairs of the robot.
        t: (M,) times [s].
        q: (M, n) identified-joint positions [rad] (the robot's joint order; locked joints at their angles).
        dq: (M, n) velocities [rad/s]; None: finite differences of q.
        ddq: (M, n) accelerations [rad/s²]; None: finite differences of dq.
        threshold: clearance required [m]; a pair closer than this is a violation (0: contact).
        model: a :class:`ClearanceModel` to reuse (default: built here).

    Returns:
        The report (``ok`` False when a checked pair comes closer than the threshold or an element
        was not checked; ``collides`` True when a pair touches).
    """
    robot = geometry.robot
    t, q = np.asarray(t, dtype=float), np.asarray(q, dtype=float)
    if q.ndim != 2 or q.shape != (t.size, robot.dof):
        raise InputError(f"clearance: q must be (M, {robot.dof}) for {t.size} samples, got {q.shape}")
    if not (math.isfinite(threshold) and threshold >= 0.0):
        raise InputError(f"clearance threshold must be >= 0 m, got {threshold!r}; pass e.g. --clearance 0.03")
    if dq is None:
        dq = np.gradient(q, t, axis=0) if t.size > 1 else np.zeros_like(q)
    if ddq is None:
        ddq = np.gradient(dq, t, axis=0) if t.size > 1 else np.zeros_like(q)
    cm = model or ClearanceModel(geometry)
    qf = robot.q_full(q)
    distances = cm.distances_batch(qf)
    names = tuple(geometry.pair_names())
    intended = geometry.intended_mask()
    found: dict[int, list[ClearanceViolation]] = {}
    for p in range(geometry.n_pairs):
        for start, stop in true_runs(distances[:, p] < threshold):
            k = start + int(np.argmin(distances[start:stop, p]))
            found.setdefault(p, []).append(ClearanceViolation(names[p], float(t[k]), float(distances[k, p]),
                                                              threshold, int(stop - start)))
    refined = 0
    if t.size > 1 and geometry.n_pairs:
        vcols = _velocity_columns(robot)
        h = np.diff(t)
        speed = np.maximum(np.abs(dq[:-1]), np.abs(dq[1:])) + 0.5 * h[:, None] * np.maximum(np.abs(ddq[:-1]),
                                                                                            np.abs(ddq[1:]))
        travel = np.zeros((t.size - 1, robot.full_model.nv))
        travel[:, vcols] = speed * h[:, None]
        bound = travel @ cm.rate_bound.T  # (M-1, P): most a distance can change in each interval
        lower = 0.5 * (distances[:-1] + distances[1:] - bound)
        both_clear = (distances[:-1] >= threshold) & (distances[1:] >= threshold)
        suspect = np.argwhere(both_clear & (lower < threshold))
        for k, p in suspect:
            refined += 1
            gap = min(distances[k, p], distances[k + 1, p]) - threshold
            n_sub = int(min(MAX_REFINE, max(2, math.ceil(bound[k, p] / max(gap, 1e-6)))))
            s = np.arange(1, n_sub) / n_sub
            qs = robot.q_full(_hermite(q[k], q[k + 1], dq[k], dq[k + 1], float(h[k]), s))
            ds = np.array([cm.distances(x)[p] for x in qs])
            seq = np.concatenate([[distances[k, p]], ds, [distances[k + 1, p]]])
            sub_lower = 0.5 * (seq[:-1] + seq[1:] - bound[k, p] / n_sub)
            worst = int(np.argmin(ds))
            if ds[worst] < threshold or sub_lower.min() < threshold:
                value = float(ds[worst]) if ds[worst] < threshold else float(sub_lower.min())
                found.setdefault(int(p), []).append(ClearanceViolation(
                    names[p], float(t[k] + s[worst] * h[k]), value, threshold, 0))
    violations, contacts = [], []
    for p in sorted(found):
        (contacts if intended[p] else violations).extend(sorted(found[p], key=lambda v: v.time))
    violations.sort(key=lambda v: (v.distance, v.time))
    return ClearanceReport(names, t, distances, float(threshold), tuple(violations), tuple(contacts), intended,
                           refined, geometry.source, geometry.unchecked, len(geometry.shapes),
                           sum(1 for s in geometry.shapes if s.kind == "convex" and s.file))


def _velocity_columns(robot) -> np.ndarray:
    """Index in the full model's velocity vector of each identified joint, (n,)."""
    full = robot.full_model
    return np.array([full.joints[full.getJointId(j)].idx_v for j in robot.joints], dtype=int)


def clearance_refusal(report: ClearanceReport, what: str, fix: str) -> LimitViolationError:
    """The error refusing a trajectory that violates the clearance; ``violations`` holds one line each.

    Args:
        report: a report with violations.
        what: the refused thing, e.g. ``"trajectory for 'ever6' (preset optimized)"``.
        fix: what would fix it, e.g. ``"use --preset optimized or pass --force"``.
    """
    contact = [v.line() for v in report.violations if v.distance < 0]
    lines = contact or report.lines()  # a refusal for contact lists the contacts (the worst first)
    what_happens = ("collides" if contact or report.threshold == 0 else
                    f"comes closer than {report.threshold * 1000:.0f} mm between collision shapes")
    error = LimitViolationError(f"{what} {what_happens} ({len(lines)} violation(s)), first {lines[0]}; "
                                f"nothing written; {fix}")
    error.violations = tuple(lines)  # type: ignore[attr-defined]
    error.kind = "collision"  # type: ignore[attr-defined]  # the CLI's warning prefix
    return error
