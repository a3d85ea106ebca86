"""An imported log against what the user said about the robot: current and torque limits.

A log whose current column holds milliamperes read as amperes (or whose torque holds N·mm read
as N·m) imports fine and fits to nonsense (a UR5 upper arm of 3929 kg). The motors file says
how much current each motor can take, and the URDF or motors file how much torque each joint
can give: a log beyond that by :data:`LIMIT_FACTOR` is refused in one line naming the column,
the value, the limit and the likely unit mistake. Motors briefly draw more than their rated
current (peak currents of 2–3× are common), hence the margin; a unit mistake is a factor of
1000, far beyond it.
"""

from __future__ import annotations

import math

import numpy as np

from sysid.errors import UnitError

__all__ = ["LIMIT_FACTOR", "check_against_limits"]

#: How far beyond a joint's current (or torque) limit a logged value may go before it is refused.
LIMIT_FACTOR = 10.0


def _column(info: dict, joint: str, kind: str) -> str:
    """The log's column (or topic field) a joint's quantity came from, for the message."""
    entry = (info.get("columns") or {}).get(joint) or {}
    name = entry.get(kind) or entry.get("log_name")
    return f"column {name!r}" if entry.get(kind) else f"{joint}'s {kind}" + (f" (log name {name!r})" if name else "")


def _unit_hint(ratio: float, unit: str | None, kind: str) -> str:
    if kind == "current":
        if ratio > 100 and unit in (None, "A"):
            return "milliamperes read as amperes? pass --current-unit mA"
        return "check --current-unit and the motors file's current_limit"
    if ratio > 100 and unit in (None, "Nm", "N·m", "N.m"):
        return "N·mm read as N·m? convert the torque to N·m, or check --effort-unit"
    return "check the torque unit and the joint's torque limit"


def check_against_limits(dataset, robot, where: str) -> None:
    """Refuse a log whose current (or measured torque) passes a limit by more than :data:`LIMIT_FACTOR`.

    Args:
        dataset: the imported :class:`sysid.dataset.Dataset` (current [A], tau [N·m]) with its
            ``import`` metadata (column names, units) and ``measured`` entry.
        robot: the :class:`sysid.model.RobotSpec` it belongs to (motors' current limits, joints'
            torque limits; an infinite limit is not checked).
        where: the log's name for the message.

    Raises:
        UnitError: one line naming the column, the value, the limit and the likely unit mistake.
    """
    meta = dict(dataset.metadata)
    info = meta.get("import") or {}
    measured = str(meta.get("measured", "current"))
    checks = []
    if "current" in measured:
        unit = info.get("current_unit") or info.get("effort_unit")
        limits = [m.current_limit if m is not None else math.inf for m in robot.motors]
        checks.append(("current", np.asarray(dataset.current), limits, "A", unit))
    else:
        unit = info.get("torque_unit") or info.get("effort_unit")
        checks.append(("torque", np.asarray(dataset.tau), [lim.torque for lim in robot.limits], "N·m", unit))
    for kind, values, limits, si, unit in checks:
        if values.size == 0:
            continue
        peak = np.max(np.abs(values), axis=0)
        for j, (joint, limit) in enumerate(zip(dataset.names, limits)):
            if not math.isfinite(limit) or not peak[j] > LIMIT_FACTOR * limit:
                continue
            ratio = float(peak[j] / limit)
            raise UnitError(
                f"{where}: {_column(info, joint, kind)} reaches {peak[j]:.6g} {si}, {ratio:.3g}x {joint}'s {kind} limit "
                f"{limit:.4g} {si} (more than {LIMIT_FACTOR:g}x is not a real {kind}); "
                f"{_unit_hint(ratio, unit, kind)}")
