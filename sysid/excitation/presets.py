"""Coefficient presets: the paper's Tables 1–2 and seeded random safe series.

* ``paper``: the EveR6 paper's excitation, for the paper's joints 1, 2 and 4 of either arm
  (the same joint-space values on both arms) of a robot whose registry entry lists the preset
  and numbers its joints as the paper does (:class:`sysid.model.bundled.PaperArm`): ω_f = 1.57 rad/s, N = 5,
  a_l = b_l = [15, −10, 15, 15, −10] deg/s (unit chosen in :mod:`sysid.excitation.fourier`),
  q_i0 = 10°, 40°, 40° (Table 1).
* ``random``: for any robot, amplitudes drawn from a seed (decaying as 1/l), offsets at the
  centre of each range, scaled to use a fraction of each position, velocity and acceleration
  limit, then shrunk until the windowed trajectory also respects the torque limits.

:func:`shrink_to_limits` scales a series' amplitudes down until the exported trajectory is
within every limit; the random preset and the optimiser's final safeguard both use it.
"""

from __future__ import annotations

import math

import numpy as np

from sysid.errors import InputError
from sysid.excitation.fourier import FourierSeries
from sysid.excitation.limits import LimitReport, check_limits
from sysid.excitation.trajectory import build_trajectory
from sysid.model.trajectory import Trajectory
from sysid.excitation.window import Timing
from sysid.model.registry import robot_entry
from sysid.model.robot import RobotSpec
from sysid.regressor.regressor import Regressor

__all__ = [
    "PAPER_OMEGA_F", "PAPER_HARMONICS", "PAPER_A_DEG_S", "PAPER_B_DEG_S", "PAPER_Q0_DEG",
    "default_preset", "paper_series", "random_series", "shrink_to_limits", "DEFAULT_OMEGA_F", "DEFAULT_HARMONICS",
]

#: Table 1: fundamental frequency [rad/s].
PAPER_OMEGA_F: float = 1.57
#: Table 2: number of harmonics.
PAPER_HARMONICS: int = 5
#: Table 2: a_l and b_l [deg/s] (the same for joints 1, 2 and 4).
PAPER_A_DEG_S: tuple[float, ...] = (15.0, -10.0, 15.0, 15.0, -10.0)
PAPER_B_DEG_S: tuple[float, ...] = (15.0, -10.0, 15.0, 15.0, -10.0)
#: Table 1: offset q_i0 [deg] of joints 1, 2 and 4.
PAPER_Q0_DEG: dict[int, float] = {1: 10.0, 2: 40.0, 4: 40.0}
#: Defaults of the other presets: the paper's frequency and harmonic count.
DEFAULT_OMEGA_F: float = PAPER_OMEGA_F
DEFAULT_HARMONICS: int = PAPER_HARMONICS

def default_preset(robot: RobotSpec) -> str:
    """The excitation preset ``sysid excite`` uses without ``--preset``: the robot's registry decides.

    ``paper`` when the registry entry lists it and every identified joint plays one of the
    paper's joints; ``optimized`` otherwise (any URDF, or a joint selection the paper does not cover).
    """
    try:
        paper_series(robot)
    except InputError:
        return "optimized"
    return "paper"


def paper_series(robot: RobotSpec) -> FourierSeries:
    """The paper's excitation (Tables 1–2) for the robot's identified joints.

    Raises:
        InputError: the robot's registry entry does not list the preset, or an identified joint
            does not play the paper's joint 1, 2 or 4.
    """
    fix = "use --preset optimized or --preset random"
    entry = robot_entry(robot.name)
    if entry is None or "paper" not in entry.excitation_presets:
        from sysid.model.bundled import BUNDLED

        able = ", ".join(sorted(n for n, e in BUNDLED.items() if "paper" in e.excitation_presets)) or "no robot"
        raise InputError(f"preset 'paper' is defined for {able} only (EveR6 paper, Tables 1-2), got robot "
                         f"{robot.name!r}; {fix}")
    numbers = [entry.paper_number(j) for j in robot.joints]
    paper = [entry.paper_arms[a].joints[k] for a in entry.paper_arms for k in sorted(PAPER_Q0_DEG)]
    others = [j for j, k in zip(robot.joints, numbers) if k not in PAPER_Q0_DEG]
    if others:
        raise InputError(f"preset 'paper' is defined for {robot.name}'s joints 1, 2 and 4 ({', '.join(paper)}) only, "
                         f"got {others}; choose --joints among those or {fix}")
    n = robot.dof
    a = np.tile(np.radians(PAPER_A_DEG_S), (n, 1))
    b = np.tile(np.radians(PAPER_B_DEG_S), (n, 1))
    q0 = np.radians([PAPER_Q0_DEG[k] for k in numbers])
    return FourierSeries(PAPER_OMEGA_F, a, b, q0)


def _centres(robot: RobotSpec) -> tuple[np.ndarray, np.ndarray]:
    """Centre of each position range [rad] (0 when unbounded) and the half-range (inf when unbounded)."""
    lim = robot.limit_arrays()
    finite = np.isfinite(lim["lower"]) & np.isfinite(lim["upper"])
    centre = np.where(finite, 0.5 * (np.where(finite, lim["lower"], 0) + np.where(finite, lim["upper"], 0)), 0.0)
    half = np.minimum(centre - lim["lower"], lim["upper"] - centre)
    return centre, half


def random_series(robot: RobotSpec, n_harmonics: int = DEFAULT_HARMONICS, omega_f: float = DEFAULT_OMEGA_F,
                  seed: int = 0, fraction: float = 0.5) -> FourierSeries:
    """A seeded random series using ``fraction`` of each position, velocity and acceleration limit.

    Amplitudes a_l, b_l are standard normal divided by l (smooth motion), offsets the centre of
    each joint's range. The series is then scaled per joint so that, over one period, its
    position swing, peak velocity and peak acceleration are at most ``fraction`` of the half
    range, the velocity limit and the acceleration limit (a joint without any finite limit
    gets a swing of ±1 rad). Torque is not considered here; see :func:`shrink_to_limits`.

    Args:
        robot: the robot (limits of its identified joints).
        n_harmonics: N (>= 1).
        omega_f: fundamental frequency [rad/s].
        seed: seed of the amplitudes.
        fraction: share of each limit to use, in (0, 1].
    """
    if int(n_harmonics) != n_harmonics or n_harmonics < 1:
        raise InputError(f"harmonics must be a whole number >= 1, got {n_harmonics!r}; pass e.g. --harmonics 5")
    if not (0.0 < fraction <= 1.0):
        raise InputError(f"fraction must be in (0, 1], got {fraction!r}")
    n_harmonics = int(n_harmonics)
    rng = np.random.default_rng(seed)
    n = robot.dof
    decay = 1.0 / np.arange(1, n_harmonics + 1)
    a = rng.standard_normal((n, n_harmonics)) * decay
    b = rng.standard_normal((n, n_harmonics)) * decay
    centre, half = _centres(robot)
    unit = FourierSeries(omega_f, a, b, centre)
    t = np.linspace(0.0, unit.period, 64 * n_harmonics, endpoint=False)
    q, dq, ddq = unit.evaluate(t)
    lim = robot.limit_arrays()
    swing = np.abs(q - centre).max(axis=0)
    ratios = np.vstack([half / swing, lim["velocity"] / np.abs(dq).max(axis=0),
                        lim["acceleration"] / np.abs(ddq).max(axis=0)])
    scale = fraction * ratios.min(axis=0)
    scale = np.where(np.isfinite(scale), scale, 1.0 / swing)
    return FourierSeries(omega_f, a * scale[:, None], b * scale[:, None], centre)


def shrink_to_limits(robot: RobotSpec, series: FourierSeries, timing: Timing, regressor: Regressor | None = None,
                     max_steps: int = 60, rows: np.ndarray | None = None
                     ) -> tuple[FourierSeries, Trajectory, LimitReport, float]:
    """Scale the amplitudes down until the windowed trajectory respects every limit.

    Velocity and acceleration scale linearly with the amplitudes; position about the offsets
    too; torque nearly so (gravity at the offsets does not). Each step shrinks by the worst
    violation ratio (at least 3 %) and checks again.

    Args:
        robot: the robot.
        series: the series to make safe; its offsets are kept.
        timing: the time layout.
        regressor: regressor for the nominal torque (default :class:`Regressor` of the robot).
        max_steps: give up after this many checks.
        rows: the samples whose torque is checked (the design's check grid,
            :func:`sysid.excitation.window.check_rows`; None: all).

    Returns:
        (series, trajectory, report, scale): the last tried series and its check; ``report.ok``
        is False when even the smallest tried scale violates a limit (e.g. gravity alone
        exceeds a torque limit at the offsets).
    """
    regressor = regressor or Regressor(robot)
    scale = 1.0
    for _ in range(max_steps):
        candidate = series.scaled(scale)
        trajectory = build_trajectory(candidate, timing, robot.joints)
        report = check_limits(robot, trajectory, regressor, torque_rows=rows)
        if report.ok:
            break
        index = {j: i for i, j in enumerate(robot.joints)}
        ratio = 1.0
        for v in report.violations:
            if v.quantity == "position":
                q0 = series.q0[index[v.joint]]
                reach, room = abs(v.value - q0), abs(v.limit - q0)
                ratio = max(ratio, reach / room if room > 0 and (v.limit - q0) * (v.value - q0) > 0 else 2.0)
            else:
                ratio = max(ratio, abs(v.value) / abs(v.limit))
        scale *= min(0.97, 0.999 / ratio) if math.isfinite(ratio) else 0.5
    return candidate, trajectory, report, scale
