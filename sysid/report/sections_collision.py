"""The report's collision section: clearance of every excitation in the folder, and its closest pose.

The clearance is recomputed from each ``traj.csv`` with the robot's collision geometry
(:mod:`sysid.collision`), so the figure shows what the checker saw, per pair and over time,
whatever version wrote the file. A robot that cannot be rebuilt from ``traj.json`` (a URDF
path that moved) gives a note, not a failure.
"""

from __future__ import annotations

import html
import math

from sysid.render.html import ReportFigure, Section, table
from sysid.report.sections import Context

__all__ = ["COLLISION_FIGURE_IDS", "collision_section"]

#: The collision figures of a run with excitations.
COLLISION_FIGURE_IDS: tuple[str, ...] = ("fig-clearance", "fig-closest-pose")


def _geometry(meta: dict):
    """The geometry the excitation was checked with: its robot, collision file, package folders, environment."""
    from sysid.collision import collision_geometry, load_environment
    from sysid.model import load_robot

    source = str(meta.get("source", ""))
    robot = meta["robot"] if source.startswith("bundled:") else source
    check = meta.get("clearance_check") or {}
    env = check.get("environment_file")
    shapes, intended = load_environment(env) if env else ([], [])
    return collision_geometry(load_robot(robot, joints=meta.get("joints") or None), shapes,
                              check.get("collision_file"), intended=intended,
                              package_dirs=tuple(check.get("package_dirs") or ()))


#: How a figure caption names each shape kind.
KIND_LABELS: dict[str, str] = {"convex": "convex hull(s) of meshes", "capsule": "capsule(s)", "sphere": "sphere(s)",
                               "box": "box(es)", "ellipsoid": "ellipsoid(s)", "plane": "plane(s)"}


def _describe(geometry) -> str:
    """What the shapes are, e.g. ``"7 convex hull(s) of meshes, 1 box(es)"`` (counts per kind)."""
    counts: dict[str, int] = {}
    for shape in geometry.shapes:
        label = KIND_LABELS.get(shape.kind, shape.kind)
        label = label if shape.link is not None else f"environment {label}"
        counts[label] = counts.get(label, 0) + 1
    return ", ".join(f"{n} {label}" for label, n in counts.items()) or "no shapes"


def _threshold(meta: dict) -> float:
    """The clearance the excitation asked for [m] (its ``--clearance``: optimiser margin = check threshold)."""
    check = meta.get("clearance_check") or {}
    value = check.get("threshold_m", check.get("margin_m"))
    return float(value) if value is not None else 0.0


def collision_section(ctx: Context) -> Section:
    """Minimum clearance over time per pair for each excitation, and a 3-D picture of the closest pose."""
    from sysid.collision import check_clearance
    from sysid.report.fig_collision import plot_clearance, plot_closest_pose

    ex = ctx.inputs.excitations
    if not ex:
        return Section("collision", "Collision clearance", (ctx.note("no excitation in the folder: no clearance figures"),))
    rows, checked = [], []
    for preset, e in ex.items():
        try:
            geometry = _geometry(e.meta)
        except Exception as exc:  # noqa: BLE001 - a report never fails on one input
            rows.append((preset, "–", "–", "–", "–", f"robot not rebuilt: {exc}"))
            continue
        tr = e.trajectory
        report = check_clearance(geometry, tr.t, tr.q, tr.dq, tr.ddq, _threshold(e.meta))
        pair, when = report.closest
        rows.append((preset, 1000 * report.min_clearance if report.pairs else "–", str(pair) if pair else "–",
                     when if pair else "–", len(report.unchecked), report.verdict()))
        if report.pairs:
            checked.append((preset, geometry, tr, report))
    parts: list = [table(["preset", "min clearance [mm]", "closest pair", "at t [s]", "elements not checked",
                          "check"], rows)]
    for preset, e in ex.items():
        unchecked = (e.meta.get("clearance_check") or {}).get("unchecked") or []
        if unchecked:
            parts.append(ctx.note(f"{preset}: {len(unchecked)} collision element(s) not checked, first "
                                  f"{html.escape(unchecked[0])}"))
    if not checked:
        parts.append(ctx.note("no checked collision pair: no clearance figures (give meshes with --package-dir, or "
                              "shapes with --collision FILE)"))
        return Section("collision", "Collision clearance", tuple(parts))
    for preset, geometry, tr, report in checked:
        threshold = report.threshold
        parts.append(ReportFigure(
            "fig-clearance" if preset == checked[0][0] else f"fig-clearance-{preset}",
            f"Clearance over time ({preset})",
            f"Signed distance of the six closest of {len(report.pairs)} checked pairs ({_describe(geometry)}) "
            "along the exported samples; below 0 the shapes interpenetrate and the trajectory is refused. "
            + (f"Dashed: the {1000 * threshold:.0f} mm asked for (optimiser margin and check threshold). "
               if threshold > 0 else "")
            + (f"{len(report.unchecked)} element(s) not checked." if report.unchecked else "Every element checked."),
            plot_clearance(report.t, report.distances, list(report.pairs), 0.0, threshold or None,
                           title=f"{preset}")))
    preset, geometry, tr, report = min(checked, key=lambda c: c[3].min_clearance)
    pair, when = report.closest
    k = int(min(range(tr.t.size), key=lambda i: abs(tr.t[i] - when))) if math.isfinite(when) else 0
    parts.append(ReportFigure(
        "fig-closest-pose", f"Closest pose ({preset}, t = {tr.t[k]:.2f} s)",
        f"Every collision shape ({_describe(geometry)}) at the sample where {html.escape(str(pair))} comes "
        "closest; red: that pair, black: the segment between its closest points.",
        plot_closest_pose(geometry, geometry.robot.q_full(tr.q[k]))))
    return Section("collision", "Collision clearance", tuple(parts))
