"""Designing an excitation trajectory: preset → series → windowed trajectory → checks and figures.

Presets:

* ``paper``: Tables 1–2 of the EveR6 paper (ever6's joints 1, 2, 4 only);
* ``optimized``: coefficients and offsets minimising the base-regressor condition number under
  the limits (:mod:`sysid.excitation.optimize`), started from the paper preset where it exists
  (same ω_f and N) and from the seeded random preset elsewhere;
* ``random``: a seeded random series scaled into the limits (any robot).

Whatever the preset, the result carries the limit report and the collision check
(:mod:`sysid.collision`) of the exported samples against ``clearance``, the one number that is
both the optimiser's margin and the check's threshold; writing a violating or colliding
trajectory is refused unless forced (:func:`sysid.excitation.io.write_excitation`), and one that
keeps clear of contact but misses ``clearance`` is written and reported as missed (its
``status``; ``sysid excite`` exits 3). A random or optimised series that misses it is shrunk
towards its offsets until it keeps it (the paper's is reported, never changed;
``clearance=None`` checks contact only and turns the shrinking off).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from sysid.errors import InputError
from sysid.collision.clearance import ClearanceReport, check_clearance
from sysid.collision.geometry import CollisionGeometry, collision_geometry
from sysid.collision.gradient import ClearanceModel
from sysid.excitation.clearance_constraint import DEFAULT_CLEARANCE_M, ClearanceConstraint
from sysid.excitation.criteria import ExcitationQuality, excitation_quality
from sysid.excitation.fourier import FourierSeries
from sysid.excitation.limits import LimitReport, check_limits
from sysid.excitation.optimize import OptimizationOptions, OptimizationReport, default_max_iter, optimize_series
from sysid.excitation.presets import (
    DEFAULT_HARMONICS, DEFAULT_OMEGA_F, PAPER_HARMONICS, PAPER_OMEGA_F, paper_series, random_series, shrink_to_limits,
)
from sysid.excitation.trajectory import at_rows, build_trajectory
from sysid.model.trajectory import Trajectory
from sysid.excitation.window import Timing, check_rows
from sysid.model.robot import RobotSpec
from sysid.regressor.base import base_parameters
from sysid.regressor.regressor import Regressor
from sysid.threads import blas_threads

__all__ = ["PRESETS", "ExcitationResult", "design_excitation", "DEFAULT_PERIODS", "DEFAULT_RATE_HZ"]

#: The presets ``sysid excite --preset`` accepts.
PRESETS: tuple[str, ...] = ("paper", "optimized", "random")
#: Default number of whole periods (the paper does not state its duration).
DEFAULT_PERIODS: int = 5
#: Default sample rate [Hz]: the paper's 10 ms control loop.
DEFAULT_RATE_HZ: float = 100.0


@dataclass(frozen=True)
class ExcitationResult:
    """A designed excitation with everything ``traj.json`` reports.

    Attributes:
        robot: robot name.
        source: where the robot came from.
        preset: ``paper``, ``optimized`` or ``random``.
        seed: seed of the random preset (or of the optimiser's random start).
        series: the Fourier series (SI).
        timing: windows, periods and sample rate.
        trajectory: the samples to export.
        limits: the limit report of those samples.
        quality: condition number and D-optimality of those samples.
        optimization: the optimiser's report (``optimized`` only).
        started_from: the optimiser's initial preset (``paper`` or ``random``), else None.
        clearance: the collision check of those samples (:func:`sysid.collision.check_clearance`), or None.
        clearance_margin: the clearance the optimiser kept [m] (None: not constrained).
        geometry_inputs: what the collision geometry was built from beyond the robot
            (``collision``: a collision YAML, ``package_dirs``, ``environment``), for the report.
    """

    robot: str
    source: str
    preset: str
    seed: int
    series: FourierSeries
    timing: Timing
    trajectory: Trajectory
    limits: LimitReport
    quality: ExcitationQuality
    optimization: OptimizationReport | None = None
    started_from: str | None = None
    clearance: ClearanceReport | None = None
    clearance_margin: float | None = None
    geometry_inputs: tuple[tuple[str, Any], ...] = ()

    def __post_init__(self) -> None:
        if self.preset not in PRESETS:
            raise InputError(f"preset must be one of {list(PRESETS)}, got {self.preset!r}")
        if self.series.n_joints != self.trajectory.n_joints:
            raise InputError("series and trajectory must describe the same joints")

    @property
    def joints(self) -> tuple[str, ...]:
        """Joint names, in the robot's order."""
        return self.trajectory.joints

    def summary(self) -> dict:
        """The figures ``--json`` prints: condition_number, duration_s, peaks, limits_ok and more."""
        out = {
            "robot": self.robot, "preset": self.preset, "joints": list(self.joints),
            "condition_number": self.quality.condition_number,
            "log_det_information": self.quality.log_det,
            "duration_s": self.timing.duration, "n_samples": self.trajectory.n_samples, "rate_hz": self.timing.rate,
            "omega_f": self.series.omega_f, "n_harmonics": self.series.n_harmonics, "periods": self.timing.periods,
            "series_offset_s": self.timing.series_offset,
            "peaks": self.limits.peaks, "limits": self.limits.limits, "usage": self.limits.usage(),
            "limits_ok": self.limits.ok, "violations": self.limits.lines(),
        }
        if self.optimization is not None:
            out["optimization"] = {**self.optimization.to_dict(), "started_from": self.started_from}
        if self.clearance is not None:
            pair, when = self.clearance.closest
            c = self.clearance
            out.update(min_clearance_m=c.min_clearance, min_clearance_pair=pair, min_clearance_time_s=when,
                       clearance_ok=c.ok, clearance_status=c.status, clearance_threshold_m=c.threshold,
                       clearance_margin_m=self.clearance_margin, clearance_pairs=len(c.pairs),
                       clearance_mesh_hulls=c.n_mesh_hulls,
                       clearance_unchecked=len(c.unchecked), clearance_unchecked_elements=list(c.unchecked),
                       collisions=c.lines(), clearance_source=c.source)
        return out

    def metadata(self) -> dict:
        """The content of ``traj.json`` (schema ``sysid.trajectory/1``)."""
        return {
            "schema": "sysid.trajectory/1",
            "robot": self.robot, "source": self.source, "joints": list(self.joints),
            "preset": self.preset, "seed": self.seed, "started_from": self.started_from,
            "units": {"t": "s", "q": "rad", "dq": "rad/s", "ddq": "rad/s^2", "a": "rad/s", "b": "rad/s",
                      "q0": "rad", "omega_f": "rad/s", "tau": "N·m"},
            "equations": "EveR6 paper eq. 8-10: q = sum a_l/(w l) sin(w l tau) - b_l/(w l) cos(w l tau) + q0, "
                         "tau = t - window.series_offset_s",
            "coefficients": self.series.to_dict(self.joints),
            "window": self.timing.to_dict(),
            "duration_s": self.timing.duration, "n_samples": self.trajectory.n_samples,
            "limits_check": self.limits.to_dict(),
            "limits_ok": self.limits.ok,
            "excitation": self.quality.to_dict(),
            "condition_number": self.quality.condition_number,
            "log_det_information": self.quality.log_det,
            "optimization": None if self.optimization is None else self.optimization.to_dict(history=True),
            "clearance_check": None if self.clearance is None else {**self.clearance.to_dict(),
                                                                    "margin_m": self.clearance_margin,
                                                                    **dict(self.geometry_inputs)},
        }


#: Amplitude factor per step of :func:`_shrink_to_clearance` and the number of steps (0.97^60 ≈ 0.16).
SHRINK_FACTOR, SHRINK_STEPS = 0.97, 60


def _shrink_to_clearance(robot: RobotSpec, series: FourierSeries, timing: Timing, regressor: Regressor,
                         geometry: CollisionGeometry, model: ClearanceModel, threshold: float,
                         rows: np.ndarray | None):
    """Scale the amplitudes by :data:`SHRINK_FACTOR` per step until every pair keeps ``threshold`` [m] (offsets kept).

    Small steps: the optimiser keeps the margin on its grid, so a design that misses it between
    grid points misses it by millimetres and loses little excitation here.

    Returns (series, trajectory, limit report, clearance report) of the first try that keeps
    ``threshold``; when none does (the offsets' pose itself is closer), the least shrunk try
    that touches nothing (the clearance reported as missed, the excitation kept), else the last.
    """
    fallback = None
    for _ in range(SHRINK_STEPS):
        series = series.scaled(SHRINK_FACTOR)
        trajectory = build_trajectory(series, timing, robot.joints)
        grid = at_rows(trajectory, rows)
        collisions = check_clearance(geometry, grid.t, grid.q, grid.dq, grid.ddq, threshold, model)
        if not collisions.violations:
            break
        if fallback is None and not collisions.collides:
            fallback = (series, trajectory, collisions)
    else:
        if fallback is not None:
            series, trajectory, collisions = fallback
    return series, trajectory, check_limits(robot, trajectory, regressor, torque_rows=rows), collisions


def _paper_available(robot: RobotSpec) -> bool:
    try:
        paper_series(robot)
    except InputError:
        return False
    return True


MAX_SAMPLES = 1e7  # ~28 h at 100 Hz, 2.8 h at 1 kHz: far beyond any excitation, well within memory


def design_excitation(
    robot: RobotSpec,
    preset: str = "paper",
    *,
    periods: int = DEFAULT_PERIODS,
    rate: float = DEFAULT_RATE_HZ,
    harmonics: int | None = None,
    omega_f: float | None = None,
    window_s: float | None = None,
    seed: int = 0,
    time_limit_s: float = 60.0,
    clearance: float | None = DEFAULT_CLEARANCE_M,
    collision: CollisionGeometry | None = None,
    max_iter: int | None = None,
    starts: int | None = None,
    workers: int | None = None,
) -> ExcitationResult:
    """Design an excitation trajectory for a robot's identified joints.

    Args:
        robot: the robot.
        preset: one of :data:`PRESETS`.
        periods: whole periods of the series between the windows.
        rate: sample rate [Hz].
        harmonics: N; None gives the paper's 5 (``paper`` accepts only 5).
        omega_f: fundamental frequency [rad/s]; None gives the paper's 1.57 (``paper`` accepts only that).
        window_s: start-blend duration [s]; None gives half a period.
        seed: seed of the random preset and of the optimiser's random start.
        time_limit_s: optimiser wall-time safety limit [s] (``optimized``): it only cuts the
            optimisation short, with a warning; the optimiser stops on ``max_iter`` or its tolerance.
        clearance: clearance [m] the optimiser keeps between the checked collision pairs
            (``optimized``) and the threshold every preset's result is checked against (the same
            number); None: no collision constraint, the result is checked for contact only.
        collision: the robot's collision geometry (default :func:`sysid.collision.collision_geometry`).
        max_iter: optimiser iterations per start and stage (``optimized``; default
            :func:`sysid.excitation.optimize.default_max_iter`: 60 up to 6 joints, 30 for 12).
        starts: starting points of the optimiser (``optimized``; default :class:`OptimizationOptions`').
        workers: processes for the starts (default: the usable cores); the design does not depend on it.

    Returns:
        The design; check ``result.limits.ok`` before sending it to a robot.

    Raises:
        InputError: unknown preset, ``paper`` on a robot without it, or a bad option.
        SolverError: the optimiser found no safe series.
    """
    started = time.perf_counter()
    options = OptimizationOptions(time_limit_s=time_limit_s, seed=int(seed),
                                  max_iter=default_max_iter(robot.dof) if max_iter is None else max_iter,
                                  **({} if starts is None else {"starts": starts}),
                                  **({} if workers is None else {"workers": workers}))
    geometry = collision if collision is not None else collision_geometry(robot)
    cmodel = ClearanceModel(geometry)
    constraint = None if clearance is None else ClearanceConstraint(cmodel, float(clearance))
    if preset not in PRESETS:
        raise InputError(f"unknown preset {preset!r}; choose one of {', '.join(PRESETS)}")
    if preset == "paper":
        for name, given, fixed in (("--harmonics", harmonics, PAPER_HARMONICS), ("--omega-f", omega_f, PAPER_OMEGA_F)):
            if given is not None and not math.isclose(float(given), fixed, rel_tol=0, abs_tol=1e-12):
                raise InputError(f"preset 'paper' fixes {name} to {fixed:g} (Tables 1-2), got {given:g}; "
                                 "drop the flag or use --preset optimized/random")
    n_h = DEFAULT_HARMONICS if harmonics is None else harmonics
    w_f = DEFAULT_OMEGA_F if omega_f is None else float(omega_f)
    if int(n_h) != n_h or n_h < 1:
        raise InputError(f"harmonics must be a whole number >= 1, got {n_h!r}; pass e.g. --harmonics 5")
    timing = Timing(w_f, periods, window_s, rate)
    if not timing.duration * timing.rate <= MAX_SAMPLES:  # --window 5.8e15 asked numpy for 5 EiB
        raise InputError(f"the trajectory would last {timing.duration:.3g} s at {timing.rate:g} Hz, more than "
                         f"{MAX_SAMPLES:g} samples; lower --window, --periods or --rate")
    regressor = Regressor(robot)
    optimization, started_from = None, None

    rows = check_rows(timing, int(n_h))  # torque, clearance and quality: on the check grid
    if preset == "paper":
        series = paper_series(robot)
        trajectory = build_trajectory(series, timing, robot.joints)
        report = check_limits(robot, trajectory, regressor, torque_rows=rows)
    elif preset == "random":
        series, trajectory, report, _ = shrink_to_limits(robot, random_series(robot, int(n_h), w_f, seed), timing,
                                                         regressor, rows=rows)
    else:
        if _paper_available(robot) and int(n_h) == PAPER_HARMONICS and w_f == PAPER_OMEGA_F:
            initial, started_from = paper_series(robot), "paper"
            if not check_limits(robot, build_trajectory(initial, timing, robot.joints), regressor,
                                torque_rows=rows).ok:
                initial = shrink_to_limits(robot, initial, timing, regressor, rows=rows)[0]
        else:
            initial = shrink_to_limits(robot, random_series(robot, int(n_h), w_f, seed), timing, regressor,
                                       rows=rows)[0]
            started_from = "random"
        # the time limit covers the whole design, set-up included; one BLAS thread: small
        # matrices, several processes (the starts), a shared machine (never over-subscribed)
        with blas_threads(1):
            base = base_parameters(regressor)
            series, optimization = optimize_series(robot, timing, initial, regressor, base,
                                                   options, started_at=started, clearance=constraint)
        trajectory = build_trajectory(series, timing, robot.joints)
        report = check_limits(robot, trajectory, regressor, torque_rows=rows)
    # optimization.final is excitation_quality() of this very trajectory: one function for every preset
    quality = (optimization.final if optimization is not None
               else excitation_quality(regressor, base_parameters(regressor), at_rows(trajectory, rows)))
    # every preset's samples are checked against the clearance asked for (the optimiser's margin:
    # one number); random and optimised series (not the paper's) are shrunk towards their offsets
    # until they keep it. Contact is refused at writing; a clearance missed is reported as missed.
    threshold = 0.0 if clearance is None else float(clearance)
    grid = at_rows(trajectory, rows)
    collisions = check_clearance(geometry, grid.t, grid.q, grid.dq, grid.ddq, threshold, cmodel)
    if collisions.violations and preset != "paper" and clearance is not None:
        series, trajectory, report, collisions = _shrink_to_clearance(robot, series, timing, regressor, geometry,
                                                                      cmodel, threshold, rows)
        quality = excitation_quality(regressor, base_parameters(regressor), at_rows(trajectory, rows))
        if optimization is not None:
            optimization = replace(optimization, final=quality)
    return ExcitationResult(robot.name, robot.source, preset, int(seed), series, timing, trajectory, report, quality,
                            optimization, started_from, collisions,
                            None if preset != "optimized" or constraint is None else constraint.margin)
