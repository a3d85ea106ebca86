"""Hug figures in the manner of the EveR6 paper: torques and trajectories for one target
(Fig. 18, 19) and the two targets compared in Cartesian space (Fig. 20)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from sysid.render.fig_common import TAU, TAU_HAT, new_figure

#: A loaded scenario run (:class:`sysid.report.scenario_runs.ScenarioRun`, the report's record of a
#: run folder's log); typed loosely here, below the report layer.
ScenarioRun = Any

__all__ = ["hand_paths", "plot_hug", "plot_hug_compare"]

_ARM_COLORS = {"l": "tab:blue", "r": "tab:orange"}


def _robot(run: ScenarioRun) -> str:
    from sysid.model.registry import DEMO_ROBOT

    return run.spec.get("robot", DEMO_ROBOT)


def _hug_joints(run: ScenarioRun):
    from sysid.scenarios.robot_joints import scenario_joints

    return scenario_joints(_robot(run), "hug")


def _hug_arms(run: ScenarioRun):
    """The hugging arms of the run's robot (its registry entry's: hand and drawn frames of each)."""
    from sysid.model.registry import scenario_arms

    return scenario_arms(_robot(run), "hug")


def hand_paths(run: ScenarioRun, frames: Sequence[str] | None = None) -> dict[str, np.ndarray]:
    """Positions (K, 3) [m] of frames over a hug run, base frame, by forward kinematics.

    The robot is the run's with the joints the hug locks (:mod:`sysid.scenarios.robot_joints`:
    joint 3 of both arms at Table 5's angle), as the hug scenario runs it. ``frames`` defaults
    to the hands of the hugging arms.
    """
    import pinocchio as pin

    from sysid.model import load_robot

    frames = tuple(arm.hand for arm in _hug_arms(run)) if frames is None else frames
    locked = {n: math.radians(v) for n, v in _hug_joints(run).locked_deg.items()}
    robot = load_robot(_robot(run)).select(joints=run.joints, locked=locked)
    model = robot.model
    data = model.createData()
    ids = {f: model.getFrameId(f) for f in frames}
    out = {f: np.empty((run.t.size, 3)) for f in frames}
    for k, q in enumerate(run.q):
        pin.framesForwardKinematics(model, data, q)
        for f, fid in ids.items():
            out[f][k] = data.oMf[fid].translation
    return out


def plot_hug(run: ScenarioRun, title: str = "") -> Any:
    """Fig. 18 / 19: (a) estimated external torques, (b) joint trajectories of joints 2 and 4.

    Panels (b) show the measured angle, the command θ_m and the variable reference θ_d of each
    arm, with the planned final angle (Table 5) dotted.
    """
    kinds = sorted({j.split("_", 1)[1] for j in run.admitted})
    fig = new_figure(11, 5.6)
    axes = fig.subplots(2, len(kinds), sharex=True, squeeze=False)
    planned = run.metrics.get("planned_final_deg", {})
    for k, kind in enumerate(kinds):
        for joint in (j for j in run.admitted if j.endswith(kind)):
            c, a = run.column(joint), run.admitted.index(joint)
            color = _ARM_COLORS.get(joint[0], "C0")
            axes[0, k].plot(run.t, run.tau_ext_est[:, c], color=color, lw=0.9, label=TAU_HAT + f" {joint}")
            axes[0, k].plot(run.t, run.tau_ext_true[:, c], color=color, lw=0.7, ls="--", alpha=0.7,
                            label=TAU + f" {joint} (contact)")
            ax = axes[1, k]
            ax.plot(run.t, np.degrees(run.q[:, c]), color=color, lw=1.0, label=f"θ {joint}")
            ax.plot(run.t, np.degrees(run.q_cmd[:, c]), color=color, lw=0.7, ls=":")
            if run.theta_d is not None:
                ax.plot(run.t, np.degrees(run.theta_d[:, a]), color=color, lw=1.2, alpha=0.5, label=f"$\\theta_d$ {joint}")
            if joint in planned:
                ax.axhline(planned[joint], color="0.5", ls=(0, (1, 2)), lw=0.9)
        axes[0, k].set_title(f"(a) external torque, {kind}", fontsize=9, loc="left")
        axes[0, k].set_ylabel("torque [N·m]")
        axes[0, k].legend(fontsize=6, loc="upper left")
        axes[1, k].set_title(f"(b) trajectory, {kind} (dotted grey: planned final angle)", fontsize=9, loc="left")
        axes[1, k].set_ylabel("angle [deg]")
        axes[1, k].set_xlabel("t [s]")
        axes[1, k].legend(fontsize=6, loc="best")
    width = run.spec.get("target_width", math.nan)
    fig.suptitle(title or f"hug, body width {width:g} m", fontsize=10)
    return fig


def plot_hug_compare(runs: Mapping[str, ScenarioRun], paths: Mapping[str, Mapping[str, np.ndarray]] | None = None,
                     body_depth: float = 0.30, body_center_x: float = 0.40) -> Any:
    """Fig. 20: the hands' paths seen from above for each target, and the final modification per joint.

    Args:
        runs: label → hug run (e.g. ``{"0.5 m": ..., "0.3 m": ...}``).
        paths: label → frame → (K, 3) positions [m]; None computes them (:func:`hand_paths`).
        body_depth, body_center_x: the body ellipse of the scenario (depth along x, centre) [m],
            :class:`sysid.runtime.human.BodyContact`'s defaults.
    """
    fig = new_figure(11, 4.6)
    ax_xy, ax_bar = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.2, 1.0]})
    s = np.linspace(0, 2 * math.pi, 200)
    for k, (label, run) in enumerate(runs.items()):
        color = f"C{k}"
        width = float(run.spec.get("target_width", math.nan))
        ax_xy.plot(body_center_x + 0.5 * body_depth * np.cos(s), 0.5 * width * np.sin(s), color=color, lw=0.8,
                   ls="--", alpha=0.8)
        given = (paths or {}).get(label)
        arms = _hug_arms(run)  # each arm's hand and its shoulder, elbow, wrist, hand frames
        wanted = tuple(dict.fromkeys(f for arm in arms for f in (arm.hand, *arm.drawn_frames)))
        frames = given if given is not None else hand_paths(run, wanted)
        for side, arm in enumerate(arms):
            hand = frames[arm.hand]
            ax_xy.plot(hand[:, 0], hand[:, 1], color=color, lw=1.0, ls=":",
                       label=f"{label}: hand path" if side == 0 else None)
            chain = [frames[f][-1] for f in arm.drawn_frames if f in frames]
            if len(chain) > 1:
                points = np.array(chain)
                ax_xy.plot(points[:, 0], points[:, 1], "-o", color=color, lw=2.0, ms=3,
                           label=f"{label}: arm at the end" if side == 0 else None)
            ax_xy.plot(hand[0, 0], hand[0, 1], "s", color="0.5", ms=4)
    ax_xy.set_aspect("equal", adjustable="datalim")
    ax_xy.set_xlabel("x [m] (forward)")
    ax_xy.set_ylabel("y [m] (left)")
    ax_xy.set_title("(a) from above: arms at the end, hand paths (dotted, squares: start), bodies (dashed)",
                    fontsize=9, loc="left")
    ax_xy.legend(fontsize=6, loc="upper left")
    joints = list(next(iter(runs.values())).metrics.get("final_modification_deg", {}))
    x = np.arange(len(joints))
    width = 0.8 / max(len(runs), 1)
    for k, (label, run) in enumerate(runs.items()):
        mod = run.metrics.get("final_modification_deg", {})
        ax_bar.bar(x + (k - len(runs) / 2 + 0.5) * width, [mod.get(j, math.nan) for j in joints], width,
                   color=f"C{k}", label=label)
    ax_bar.set_xticks(x, joints)
    ax_bar.set_ylabel("|planned − final| [deg]")
    ax_bar.set_title("(b) modification of the final angles by the contact", fontsize=9, loc="left")
    ax_bar.legend(fontsize=7)
    return fig
