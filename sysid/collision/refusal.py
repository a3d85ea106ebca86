"""Refusing a trajectory whose links touch: :func:`refuse_collisions`, checked block by block.

The recorder and the reach planner refuse, before anything is written, a reference in which a
checked pair of collision shapes comes into contact (:func:`sysid.collision.clearance.check_clearance`
at threshold 0). The check runs over blocks that share their edge samples, so its memory is one
block's whatever the trajectory's length, and a trajectory file read block by block
(:mod:`sysid.model.trajectory_stream`) is checked without being held whole.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator

import numpy as np

from sysid.collision.clearance import ClearanceReport, ClearanceViolation, check_clearance, clearance_refusal, true_runs
from sysid.collision.geometry import CollisionGeometry
from sysid.collision.gradient import ClearanceModel
from sysid.errors import InputError

__all__ = ["REFUSE_BLOCK", "refuse_collisions", "refuse_collisions_in_blocks"]


#: Samples per block of :func:`refuse_collisions` (its memory does not grow with the trajectory's length).
REFUSE_BLOCK: int = 4096


def refuse_collisions(robot, t: np.ndarray, q: np.ndarray, dq: np.ndarray | None, ddq: np.ndarray | None,
                      what: str, fix: str, environment=None, collision=None,
                      package_dirs=(), *, block: int = REFUSE_BLOCK) -> tuple[ClearanceViolation, ...]:
    """Check a trajectory of ``robot`` (its own collision geometry) and raise when it collides.

    The trajectory is checked in blocks of ``block`` samples that share their end samples, so
    every sample and every interval between two samples is checked once and the memory held
    is that of one block, whatever the trajectory's length. A run of touching samples that
    crosses a block edge is one violation, as in :func:`check_clearance`.

    Args:
        robot: the :class:`sysid.model.RobotSpec`.
        t, q, dq, ddq: as for :func:`check_clearance`.
        what, fix: the refusal's wording (see :func:`clearance_refusal`).
        environment: path of an ``env.yaml`` (:func:`sysid.collision.load_environment`), or None.
        collision: a collision YAML replacing or extending the robot's shapes (``--collision``), or None.
        package_dirs: folders holding the packages of ``package://`` mesh URIs (``--package-dir``).
        block: samples per block (>= 2).

    Returns:
        The intended contacts (reported, not refused), when nothing collides (a warning names the
        elements it could not check).

    Raises:
        LimitViolationError: a checked pair comes into contact; ``violations`` holds one line each.
    """
    if block < 2:
        raise InputError(f"clearance block: expected at least 2 samples, got {block}")
    t, q = np.asarray(t, dtype=float), np.asarray(q, dtype=float)
    if dq is None:  # the differences of the whole trajectory, not of each block
        dq = np.gradient(q, t, axis=0) if t.size > 1 else np.zeros_like(q)
    if ddq is None:
        ddq = np.gradient(dq, t, axis=0) if t.size > 1 else np.zeros_like(q)
    return refuse_collisions_in_blocks(robot, _array_blocks(t, q, dq, ddq, block), what, fix, environment, collision,
                                       package_dirs)


def refuse_collisions_in_blocks(robot, blocks: Iterable[tuple], what: str, fix: str, environment=None,
                                collision=None, package_dirs=()) -> tuple[ClearanceViolation, ...]:
    """:func:`refuse_collisions` of a trajectory given block by block (a file never held whole).

    Args:
        robot, what, fix, environment, collision, package_dirs: as for :func:`refuse_collisions`.
        blocks: (t, q, dq, ddq) per block, as for :func:`check_clearance`, each block after the
            first starting at the previous one's last sample.

    Returns:
        The intended contacts, when nothing collides.

    Raises:
        LimitViolationError: a checked pair comes into contact.
    """
    from sysid.collision.environment import load_environment
    from sysid.collision.geometry import collision_geometry

    shapes, intended = load_environment(environment) if environment is not None else ([], [])
    geometry = collision_geometry(robot, shapes, collision, intended=intended, package_dirs=package_dirs)
    violations, contacts = _blocked_violations(geometry, blocks)
    if any(v.distance < 0 for v in violations):
        report = ClearanceReport(tuple(geometry.pair_names()), np.zeros(0), np.zeros((0, geometry.n_pairs)), 0.0,
                                 violations, contacts, geometry.intended_mask())
        raise clearance_refusal(report, what, fix)
    if geometry.unchecked:  # never silently "clear": what was not checked is said
        import warnings

        warnings.warn(f"clearance of {what}: {len(geometry.unchecked)} collision element(s) not checked, first "
                      f"{geometry.unchecked[0]}", stacklevel=2)
    return contacts


def _array_blocks(t: np.ndarray, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray, block: int) -> Iterator[tuple]:
    """(t, q, dq, ddq) blocks of ``block`` samples, each after the first starting at the previous one's last."""
    lo = 0
    while True:
        hi = min(lo + block - 1, t.size - 1)
        yield t[lo:hi + 1], q[lo:hi + 1], dq[lo:hi + 1], ddq[lo:hi + 1]
        if hi >= t.size - 1:
            return
        lo = hi


def _blocked_violations(geometry: CollisionGeometry, blocks: Iterable[tuple]
                        ) -> tuple[tuple[ClearanceViolation, ...], tuple[ClearanceViolation, ...]]:
    """Contact violations and intended contacts of :func:`check_clearance` at threshold 0, one block at a time.

    ``blocks`` yields (t, q, dq, ddq), each block after the first starting at the previous one's
    last sample. Sampled runs are rebuilt from each block's distances and joined across block
    edges; the between-samples findings are each block's own (every interval lies in exactly one block).
    """
    cm = ClearanceModel(geometry)
    names, intended = tuple(geometry.pair_names()), geometry.intended_mask()
    found: dict[int, list[ClearanceViolation]] = {}
    open_runs: dict[int, tuple[int, float, float]] = {}  # pair -> (samples, worst distance, its time)
    blocks = iter(blocks)
    current = next(blocks, None)
    first = True
    while current is not None:
        following = next(blocks, None)
        t, q, dq, ddq = current
        rep = check_clearance(geometry, t, q, dq, ddq, 0.0, cm)
        for v in rep.violations + rep.contacts:
            if v.n_samples == 0:
                found.setdefault(names.index(v.pair), []).append(v)
        skip = 0 if first else 1  # the shared first sample was scanned with the previous block
        d, tb = rep.distances[skip:], rep.t[skip:]
        for p in range(geometry.n_pairs):
            if p in open_runs and not (d.shape[0] and d[0, p] < 0.0):  # the run ended on the shared sample
                n0, d0, t0 = open_runs.pop(p)
                found.setdefault(p, []).append(ClearanceViolation(names[p], t0, d0, 0.0, n0))
            for start, stop in true_runs(d[:, p] < 0.0):
                k = start + int(np.argmin(d[start:stop, p]))
                count, dist, when = int(stop - start), float(d[k, p]), float(tb[k])
                if start == 0 and p in open_runs:
                    n0, d0, t0 = open_runs.pop(p)
                    count, (dist, when) = count + n0, min((d0, t0), (dist, when))
                if stop == d.shape[0] and following is not None:
                    open_runs[p] = (count, dist, when)
                else:
                    found.setdefault(p, []).append(ClearanceViolation(names[p], when, dist, 0.0, count))
        current, first = following, False
    violations, contacts = [], []
    for p in sorted(found):
        (contacts if intended[p] else violations).extend(sorted(found[p], key=lambda v: v.time))
    violations.sort(key=lambda v: (v.distance, v.time))
    return tuple(violations), tuple(contacts)
