"""Collision figures: minimum clearance over time per pair, and the closest pose in 3-D.

Both return a matplotlib Figure (Agg). The 3-D picture draws every shape of the robot's
collision geometry at one configuration — capsules as a cylinder with spherical ends, spheres
and ellipsoids as surfaces, boxes as their edges, convex hulls of meshes as their faces — with
the closest pair in red and the segment between its closest points.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["plot_clearance", "plot_closest_pose"]


def plot_clearance(t: np.ndarray, distances: np.ndarray, pairs: list[str], threshold: float = 0.0,
                   margin: float | None = None, n_pairs: int = 6, title: str = "") -> Any:
    """Distance over time of the ``n_pairs`` closest pairs.

    Args:
        t: (M,) times [s].
        distances: (M, P) signed distances [m].
        pairs: (P,) pair names.
        threshold: refused below this [m] (drawn red).
        margin: the optimiser's margin [m] (drawn dashed), or None.
        n_pairs: how many of the closest pairs to draw.
        title: axes title.
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.0, 3.6), layout="constrained")
    ax = fig.add_subplot()
    order = np.argsort(distances.min(axis=0))[:n_pairs]
    for p in order:
        ax.plot(t, 1000 * distances[:, p], lw=1.0, label=f"{pairs[p]} (min {1000 * distances[:, p].min():.1f} mm)")
    ax.axhline(1000 * threshold, color="red", lw=1.0, label="contact" if threshold == 0 else "refused below")
    if margin is not None:
        ax.axhline(1000 * margin, color="grey", ls="--", lw=1.0, label=f"asked for {1000 * margin:.0f} mm")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("distance [mm]")
    ax.set_title(title or "Minimum clearance over time (closest pairs)")
    ax.legend(fontsize=7, loc="upper right", ncol=2)
    ax.grid(alpha=0.3)
    return fig


def _sphere(ax: Any, center: np.ndarray, radii: np.ndarray, color: str, rot: np.ndarray | None = None) -> None:
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 16), np.linspace(0, np.pi, 9))
    pts = np.stack([np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v)], axis=-1) * radii
    if rot is not None:
        pts = pts @ rot.T
    pts = pts + center
    ax.plot_surface(pts[..., 0], pts[..., 1], pts[..., 2], color=color, alpha=0.35, linewidth=0)


def _capsule(ax: Any, a: np.ndarray, b: np.ndarray, radius: float, color: str) -> None:
    axis = b - a
    length = float(np.linalg.norm(axis))
    if length > 1e-9:
        z = axis / length
        x = np.cross([1.0, 0, 0] if abs(z[0]) < 0.9 else [0, 1.0, 0], z)
        x /= np.linalg.norm(x)
        y = np.cross(z, x)
        u, s = np.meshgrid(np.linspace(0, 2 * np.pi, 16), np.linspace(0, 1, 2))
        pts = (a + s[..., None] * axis + radius * (np.cos(u)[..., None] * x + np.sin(u)[..., None] * y))
        ax.plot_surface(pts[..., 0], pts[..., 1], pts[..., 2], color=color, alpha=0.35, linewidth=0)
    for end in (a, b):
        _sphere(ax, end, np.full(3, radius), color)


def _box(ax: Any, center: np.ndarray, rot: np.ndarray, size: np.ndarray, color: str) -> None:
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * (0.5 * size)
    world = corners @ rot.T + center
    for i in range(8):
        for j in range(i + 1, 8):
            if np.sum(np.abs(corners[i] - corners[j]) > 1e-12) == 1:
                ax.plot(*world[[i, j]].T, color=color, lw=1.0)


def _hull(ax: Any, points: np.ndarray, color: str) -> None:
    """A convex hull (K, 3) [m] in the world frame as its translucent faces."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection
    from scipy.spatial import ConvexHull

    faces = points[ConvexHull(points).simplices]
    ax.add_collection3d(Poly3DCollection(faces, facecolor=color, edgecolor=color, linewidths=0.1, alpha=0.25))


def _view(ax: Any, points: np.ndarray) -> None:
    """Equal axes around the robot's shapes (hull vertices, other shapes' centres): half-width the
    farthest point plus 10 cm (a capsule's or sphere's size)."""
    centre = 0.5 * (points.min(axis=0) + points.max(axis=0))
    lim = max(0.2, float(np.max(np.abs(points - centre))) + 0.1)
    ax.set_xlim(centre[0] - lim, centre[0] + lim)
    ax.set_ylim(centre[1] - lim, centre[1] + lim)
    ax.set_zlim(centre[2] - lim, centre[2] + lim)


def plot_closest_pose(geometry: Any, q_full: np.ndarray, title: str = "") -> Any:
    """Every collision shape at configuration q_full (nq,), the closest checked pair in red.

    Args:
        geometry: a :class:`sysid.collision.CollisionGeometry`.
        q_full: full-model configuration [rad].
        title: axes title.
    """
    from matplotlib.figure import Figure

    from sysid.collision.gradient import ClearanceModel

    model = ClearanceModel(geometry)
    d = model.distances(q_full)
    closest = int(np.argmin(d)) if d.size else -1
    hot = set(map(int, geometry.pairs[closest])) if closest >= 0 else set()
    fig = Figure(figsize=(6.4, 6.0), layout="constrained")
    ax = fig.add_subplot(projection="3d")
    reach: list[np.ndarray] = []
    for k, shape in enumerate(geometry.shapes):
        m = model.gd.oMg[k]
        rot, pos = np.asarray(m.rotation), np.asarray(m.translation)
        color = "tab:red" if k in hot else ("tab:green" if shape.link is None else "tab:blue")
        if shape.kind == "capsule":
            half = 0.5 * shape.length * rot[:, 2]
            _capsule(ax, pos - half, pos + half, shape.radius, color)
        elif shape.kind == "sphere":
            _sphere(ax, pos, np.full(3, shape.radius), color)
        elif shape.kind == "ellipsoid":
            _sphere(ax, pos, np.minimum(shape.size, [1.0, 1.0, 0.4]), color, rot)
        elif shape.kind == "box":
            _box(ax, pos, rot, np.asarray(shape.size), color)
        elif shape.kind == "convex":
            _hull(ax, np.asarray(shape.points) @ rot.T + pos, color)
        if shape.link is not None:
            extent = np.asarray(shape.points) @ rot.T + pos if shape.kind == "convex" else pos[None, :]
            reach.append(extent)
    if closest >= 0:
        res = model.gd.distanceResults[closest]
        p1, p2 = np.asarray(res.getNearestPoint1()), np.asarray(res.getNearestPoint2())
        ax.plot(*np.vstack([p1, p2]).T, color="black", lw=2.0, marker="o", ms=3)
        ax.set_title(title or f"closest pair {geometry.pair_names()[closest]}: {1000 * d[closest]:.1f} mm", fontsize=9)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_box_aspect((1, 1, 1))
    _view(ax, np.vstack(reach) if reach else np.zeros((1, 3)))
    return fig
