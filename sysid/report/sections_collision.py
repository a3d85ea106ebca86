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
    from sysid.collision import collision_geometry
    from sysid.model import load_robot

    source = str(meta.get("source", ""))
    robot = meta["robot"] if source.startswith("bundled:") else source
    return collision_geometry(load_robot(robot, joints=meta.get("joints") or None))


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
            rows.append((preset, "–", "–", "–", f"robot not rebuilt: {exc}"))
            continue
        tr = e.trajectory
        report = check_clearance(geometry, tr.t, tr.q, tr.dq, tr.ddq, 0.0)
        margin = (e.meta.get("clearance_check") or {}).get("margin_m")
        pair, when = report.closest
        rows.append((preset, 1000 * report.min_clearance, str(pair), when,
                     "ok" if report.ok else f"{len(report.violations)} collision(s)"))
        checked.append((preset, geometry, tr, report, margin))
    parts: list = [table(["preset", "min clearance [mm]", "closest pair", "at t [s]", "check"], rows)]
    if not checked:
        return Section("collision", "Collision clearance", tuple(parts))
    for preset, geometry, tr, report, margin in checked:
        parts.append(ReportFigure(
            "fig-clearance" if preset == checked[0][0] else f"fig-clearance-{preset}",
            f"Clearance over time ({preset})",
            f"Signed distance of the six closest of {len(report.pairs)} checked pairs (capsules per link, the "
            "chest and head, environment shapes) along the exported samples; below 0 the shapes interpenetrate "
            "and the trajectory is refused. Dashed: the optimiser's margin.",
            plot_clearance(report.t, report.distances, list(report.pairs), 0.0, margin, title=f"{preset}")))
    preset, geometry, tr, report, _ = min(checked, key=lambda c: c[3].min_clearance)
    pair, when = report.closest
    k = int(min(range(tr.t.size), key=lambda i: abs(tr.t[i] - when))) if math.isfinite(when) else 0
    parts.append(ReportFigure(
        "fig-closest-pose", f"Closest pose ({preset}, t = {tr.t[k]:.2f} s)",
        f"Every collision shape at the sample where {html.escape(str(pair))} comes closest; red: that pair, "
        "black: the segment between its closest points.",
        plot_closest_pose(geometry, geometry.robot.q_full(tr.q[k]))))
    return Section("collision", "Collision clearance", tuple(parts))
