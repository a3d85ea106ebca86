"""The clearance check's cost per sample against the bare coal distance calls it is made of.

Measured: :func:`sysid.collision.check_clearance` on a smooth random 12-joint ever6 trajectory
(every checked pair at every sample, the rate bound between samples and any refinement, the
grouping into violations). Floor: for the same samples and pairs, the bare ``coal.distance``
call per pair on placements computed beforehand (outside the timing) — the distance queries
themselves and nothing else. The library path computes the placements and distances in one
``pinocchio.computeDistances`` call per sample, which is why it can come out below 1.
"""

from __future__ import annotations

import numpy as np

__all__ = ["clearance_bench", "clearance_floor"]


def _trajectory(robot, seconds: float, rate: float, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    lim = robot.limit_arrays()
    centre, half = 0.5 * (lim["upper"] + lim["lower"]), 0.5 * (lim["upper"] - lim["lower"])
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, seconds, 1.0 / rate)
    w = 2 * np.pi * rng.uniform(0.1, 0.5, (3, robot.dof))
    phase = rng.uniform(0, 2 * np.pi, (3, robot.dof))
    q = centre + 0.3 * half * np.sin(t[:, None, None] * w + phase).sum(axis=1)
    dq = 0.3 * half * (w * np.cos(t[:, None, None] * w + phase)).sum(axis=1)
    return t, q, dq


def clearance_floor(geometry, q_full: np.ndarray) -> float:
    """Wall time [s] of the bare ``coal.distance`` call for every checked pair at every configuration (M, nq)."""
    import time

    import coal
    import pinocchio as pin

    model = geometry.robot.full_model
    data, gd = model.createData(), geometry.create_data()
    geoms = [o.geometry for o in geometry.geom_model.geometryObjects]
    placements = []
    for q in q_full:
        pin.updateGeometryPlacements(model, data, geometry.geom_model, gd, q)
        placements.append([coal.Transform3s(m) for m in gd.oMg])
    request, result = coal.DistanceRequest(), coal.DistanceResult()
    request.enable_signed_distance, request.gjk_tolerance = True, 1e-9
    pairs = [(int(a), int(b)) for a, b in geometry.pairs]
    start = time.perf_counter()
    for tf in placements:
        for a, b in pairs:
            coal.distance(geoms[a], tf[a], geoms[b], tf[b], request, result)
    return time.perf_counter() - start


def clearance_bench(seconds: float, repeats: int, rate: float = 100.0) -> tuple[dict, dict]:
    """``clearance_ratio`` and its details: per-sample cost of check_clearance over the bare coal calls."""
    from sysid.bench.floors import best_time
    from sysid.collision import ClearanceModel, check_clearance, collision_geometry
    from sysid.model import load_robot
    from sysid.model.registry import DEMO_ROBOT

    robot = load_robot(DEMO_ROBOT, joints=[])
    geometry = collision_geometry(robot)
    model = ClearanceModel(geometry)
    t, q, dq = _trajectory(robot, seconds, rate, seed=0)
    qf = robot.q_full(q)
    measured, floor = float("inf"), float("inf")
    for _ in range(repeats):  # alternate, so both see the same load
        measured = min(measured, best_time(lambda: check_clearance(geometry, t, q, dq, None, 0.0, model), 1))
        floor = min(floor, clearance_floor(geometry, qf))
    n = t.size
    detail = {"samples": n, "pairs": geometry.n_pairs, "rate_hz": rate,
              "check_us_per_sample": 1e6 * measured / n, "bare_coal_us_per_sample": 1e6 * floor / n,
              "how": "check_clearance (distances, rate bound, refinement) vs coal.distance per checked pair"}
    return {"clearance_ratio": measured / floor}, detail
