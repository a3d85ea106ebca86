"""What ``sysid inspect`` reports: a robot's joints, drives and parameter counts."""

from __future__ import annotations

import math
from collections.abc import Iterable

from sysid.model.robot import RobotSpec
from sysid.regressor.base import base_parameters
from sysid.regressor.friction import DEFAULT_TERMS, FrictionModel
from sysid.regressor.regressor import Regressor

__all__ = ["inspect_robot", "format_inspection"]


def inspect_robot(robot: RobotSpec, friction_terms: Iterable[str] = DEFAULT_TERMS) -> dict:
    """Summarise a robot for people and machines.

    Returns:
        A JSON-friendly dict with the keys robot, dof, joints (per identified joint: name,
        link, limits, motor, friction), identified_joints, locked_joints_deg, n_standard,
        n_base, base_parameters (names and combinations) and friction_terms.
    """
    regressor = Regressor(robot, FrictionModel.uniform(robot.joints, friction_terms))
    base = base_parameters(regressor)
    out = robot.summary()
    out.update({
        "n_standard": regressor.n_params,
        "n_base": base.rank,
        "friction_terms": list(regressor.friction.terms[0]) if robot.dof else [],
        "base_parameters": [{"name": n, "combination": c} for n, c in zip(base.names, base.combinations())],
    })
    return out


def _deg(value: float | None) -> str:
    return "inf" if value is None else f"{math.degrees(value):.1f}"


def format_inspection(info: dict, show_base: bool = False) -> str:
    """Human-readable text of :func:`inspect_robot`'s result."""
    jw = max([5, *(len(j["name"]) for j in info["joints"])])
    lw = max([4, *(len(j["link"]) for j in info["joints"])])
    lines = [
        f"robot {info['robot']} ({info['source']}): {info['dof']} identified of "
        f"{len(info['movable_joints'])} movable joints",
        f"{'joint':<{jw}} {'link':<{lw}} {'range [deg]':>17} {'vel':>6} {'acc':>6} {'torque':>7}"
        f" {'N':>5} {'K':>7} {'I_max':>6} {'Ia':>7} {'fv':>6} {'fc':>6}",
    ]
    for j in info["joints"]:
        lim, mot, fr = j["limits"], j["motor"] or {}, j["friction"]
        def num(v, fmt):
            return "-".rjust(int(fmt.split(".")[0])) if v is None else format(v, fmt)
        lines.append(
            f"{j['name']:<{jw}} {j['link']:<{lw}} {_deg(lim['lower']):>8},{_deg(lim['upper']):>8} "
            f"{num(lim['velocity'], '6.2f')} {num(lim['acceleration'], '6.1f')} {num(lim['torque'], '7.2f')} "
            f"{num(mot.get('gear_ratio'), '5.0f')} {num(mot.get('torque_constant'), '7.4f')} "
            f"{num(mot.get('current_limit'), '6.2f')} {num(mot.get('armature'), '7.4f')} "
            f"{fr['viscous']:6.3f} {fr['coulomb']:6.3f}"
        )
    if info["locked_joints_deg"]:
        locks = ", ".join(f"{k}={v:.1f}" for k, v in info["locked_joints_deg"].items())
        lines.append(f"locked [deg]: {locks}")
    lines.append(
        f"parameters: {info['n_standard']} standard, {info['n_base']} base "
        f"(friction terms per joint: {', '.join(info['friction_terms'])})"
    )
    if show_base:
        lines.extend(f"  {b['combination']}" for b in info["base_parameters"])
    return "\n".join(lines)
