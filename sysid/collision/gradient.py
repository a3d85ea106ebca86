"""Distances between the checked pairs, their gradients, and the bound on how fast they can change.

:class:`ClearanceModel` evaluates, for full-model configurations:

* ``d_p(q)`` — the signed distance of every checked pair p [m] (negative: penetration depth),
  by ``pinocchio.computeDistances`` (coal: GJK/EPA, analytic for capsule pairs);
* ``∂d_p/∂q`` — from the closest points ``p_a, p_b`` and the unit normal n (from a to b):
  ``∂d/∂q = nᵀ (J_b(p_b) − J_a(p_a))`` with the point Jacobians ``J(p) = J_v − [p − o]ₓ J_ω``
  of pinocchio's joint Jacobians (LOCAL_WORLD_ALIGNED, origin o); exact where the closest
  points are unique (tests check it against finite differences);
* ``R`` (P, nv) — per pair and joint a bound on ``|∂d_p/∂q_j|``: a revolute joint moves a
  shape's points at most ``ρ·|q̇_j|`` where ρ bounds their distance from the joint (the joint
  offsets down the chain plus the shape's extent), a prismatic one at ``|q̇_j|``; joints above
  the pair's common ancestor move both shapes rigidly and count 0. So
  ``|ḋ_p| ≤ Σ_j R[p, j] |q̇_j|`` — the rate bound that catches tunnelling between samples.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pinocchio as pin

from sysid.collision.geometry import CollisionGeometry

__all__ = ["ClearanceModel", "soft_min"]


def soft_min(d: np.ndarray, beta: float) -> tuple[float, np.ndarray]:
    """``−(1/β) log Σ exp(−β d)`` (a lower bound of min d, within log(P)/β) and its weights (P,) summing to 1."""
    d = np.asarray(d, dtype=float)
    lo = float(d.min())
    e = np.exp(-beta * (d - lo))
    s = float(e.sum())
    return lo - math.log(s) / beta, e / s


def _chain(model: pin.Model, j: int) -> list[int]:
    out = [j]
    while j != 0:
        j = model.parents[j]
        out.append(j)
    return out


class ClearanceModel:
    """Per-sample distance queries on a :class:`CollisionGeometry` (not thread-safe: one data each).

    Args:
        geometry: the shapes and pairs.
    """

    def __init__(self, geometry: CollisionGeometry) -> None:
        self.geometry = geometry
        self.model = geometry.robot.full_model
        self.data = self.model.createData()
        self.gm = geometry.geom_model
        self.gd = geometry.create_data()
        self.n_pairs = geometry.n_pairs
        self._results = self.gd.distanceResults
        self.rate_bound = self._rate_bound()

    # ----------------------------------------------------------------- bound
    def _rate_bound(self) -> np.ndarray:
        """R (P, nv): bound on |∂d_p/∂q_j| (see the module docstring)."""
        model, g = self.model, self.geometry
        reach = np.array([np.linalg.norm(model.jointPlacements[j].translation) for j in range(model.njoints)])
        out = np.zeros((self.n_pairs, model.nv))
        for p, (a, b) in enumerate(g.pairs):
            ca, cb = _chain(model, int(g.joint_of[a])), _chain(model, int(g.joint_of[b]))
            common = next(j for j in ca if j in cb)
            for shape_index, chain in ((a, ca), (b, cb)):
                obj = self.gm.geometryObjects[int(shape_index)]
                extent = np.linalg.norm(obj.placement.translation) + _shape_radius(g.shapes[int(shape_index)])
                below = 0.0  # distance bound from the current joint's origin to the shape
                for j in chain[:chain.index(common)]:
                    rho = below + extent
                    joint = model.joints[j]
                    kind = joint.shortname()
                    if joint.nv != 1:
                        out[p, joint.idx_v:joint.idx_v + joint.nv] = math.inf
                    else:
                        out[p, joint.idx_v] += 1.0 if "Prismatic" in kind or "JointModelP" in kind else rho
                    below += reach[j]
        return out

    # ----------------------------------------------------------------- queries
    def distances(self, q: np.ndarray) -> np.ndarray:
        """Signed distance of every checked pair (P,) [m] at a full configuration q (nq,)."""
        pin.computeDistances(self.model, self.data, self.gm, self.gd, q)
        return np.fromiter((r.min_distance for r in self._results), float, self.n_pairs)

    def distances_batch(self, q: np.ndarray) -> np.ndarray:
        """(M, P) signed distances [m] for configurations q (M, nq)."""
        out = np.empty((len(q), self.n_pairs))
        for k, qk in enumerate(q):
            out[k] = self.distances(qk)
        return out

    def gradients(self, q: np.ndarray, which: np.ndarray | None = None,
                  distances: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Distances (P,) [m] and gradients (P, nv) [m/rad] at q (nq,); rows outside ``which`` are 0.

        Args:
            q: full configuration.
            which: indices of the pairs whose gradient is needed (default all).
            distances: :meth:`distances` at this very q, just computed (its closest points are
                reused); None: computed here.
        """
        model, data = self.model, self.data
        d = self.distances(q) if distances is None else distances
        pin.computeJointJacobians(model, data, q)
        grad = np.zeros((self.n_pairs, model.nv))
        pairs, joint_of = self.geometry.pairs, self.geometry.joint_of
        frames: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # joint -> (J (6, nv), origin)
        w = np.empty(6)
        for p in range(self.n_pairs) if which is None else which:
            res = self._results[int(p)]
            n = res.normal
            w[:3] = n
            row = grad[p]
            for shape, point, sign in ((pairs[p, 0], res.getNearestPoint1(), -1.0),
                                       (pairs[p, 1], res.getNearestPoint2(), 1.0)):
                j = int(joint_of[shape])
                if j == 0:
                    continue
                if j not in frames:
                    frames[j] = (pin.getJointJacobian(model, data, j, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED),
                                 data.oMi[j].translation)
                jac, origin = frames[j]
                # v_p = v_o + ω × r, so nᵀ v_p = [n; r × n]ᵀ J q̇ (J = [J_v; J_ω], r = p − o)
                r = point - origin
                w[3], w[4], w[5] = r[1] * n[2] - r[2] * n[1], r[2] * n[0] - r[0] * n[2], r[0] * n[1] - r[1] * n[0]
                row += sign * (w @ jac)  # one (6,) x (6, nv) product; np.cross costs 5x this on 3-vectors
        return d, grad


def _shape_radius(shape: Any) -> float:
    """Largest distance of the shape's points from its own placement origin [m]."""
    if shape.kind == "capsule":
        return 0.5 * shape.length + shape.radius
    if shape.kind == "sphere":
        return shape.radius
    if shape.kind == "box":
        return 0.5 * float(np.linalg.norm(shape.size))
    if shape.kind == "ellipsoid":
        return float(np.max(shape.size))
    if shape.kind == "convex":  # vertices in the parent frame, placed at its origin
        return float(np.max(np.linalg.norm(shape.points, axis=1)))
    return math.inf
