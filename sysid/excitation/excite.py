"""``sysid excite`` as one library call: design, check, write (or refuse), plot; and its text summary."""

from __future__ import annotations

import math
import warnings
from dataclasses import replace
from pathlib import Path

from sysid.excitation.clearance_constraint import DEFAULT_CLEARANCE_M
from sysid.excitation.design import DEFAULT_PERIODS, DEFAULT_RATE_HZ, ExcitationResult, design_excitation
from sysid.excitation.io import write_excitation
from sysid.model.robot import RobotSpec

__all__ = ["MAX_CONDITION_NUMBER", "MIN_RANGE_DEG", "clearance_line", "excite", "excitation_failures",
           "format_summary"]

# A trajectory that does not excite is refused, not written with "limits: ok". The paper's
# preset on ever6 has κ 532 and the presets 20-100; a κ of 1e4 leaves a base direction 1e4
# times less excited than the best one (its estimate 1e4 times noisier), and a joint that moves
# less than half a degree shows neither its friction nor its inertia. The case: q 25.0-25.0°,
# κ 3.8e7 (limits that cannot be met shrink the series to nothing).
MAX_CONDITION_NUMBER = 1e4
MIN_RANGE_DEG = 0.5


def excitation_failures(result: ExcitationResult) -> list[str]:
    """Why a design does not excite, one line each (empty: it does)."""
    out = []
    kappa = result.quality.condition_number
    if not kappa <= MAX_CONDITION_NUMBER:
        out.append(f"condition number {kappa:.3g} above {MAX_CONDITION_NUMBER:g}: some base parameters are "
                   "barely excited")
    for joint in result.joints:
        p = result.limits.peaks[joint]
        moved = math.degrees(p["q_max"] - p["q_min"])
        if not moved >= MIN_RANGE_DEG:
            out.append(f"{joint} moves {moved:.3g} deg (range {math.degrees(p['q_min']):.1f} to "
                       f"{math.degrees(p['q_max']):.1f} deg), less than {MIN_RANGE_DEG:g} deg")
    return out


def excite(
    robot: RobotSpec,
    output: str | Path,
    preset: str | None = None,
    *,
    periods: int = DEFAULT_PERIODS,
    rate: float = DEFAULT_RATE_HZ,
    harmonics: int | None = None,
    omega_f: float | None = None,
    window_s: float | None = None,
    seed: int = 0,
    time_limit_s: float = 60.0,
    max_iter: int | None = None,
    starts: int | None = None,
    workers: int | None = None,
    force: bool = False,
    plot: str | Path | None = None,
    clearance: float | None = DEFAULT_CLEARANCE_M,
    environment: str | Path | None = None,
    collision: str | Path | None = None,
    package_dirs: tuple[str | Path, ...] = (),
) -> ExcitationResult:
    """Design an excitation and write ``output`` (CSV) and the JSON beside it; optionally a PNG.

    Arguments are those of :func:`sysid.excitation.design_excitation`, plus:

    Args:
        preset: ``paper``, ``optimized`` or ``random``; None: the robot's default
            (:func:`sysid.excitation.presets.default_preset`: ``optimized`` without a paper preset).
        output: the CSV path (``traj.csv``; ``traj.json`` goes beside it).
        force: write even a trajectory that violates a limit or does not excite.
        plot: optional PNG path for :func:`sysid.excitation.plot.save_plot` (drawn after writing).
        clearance: margin [m] the optimiser keeps between collision pairs (None: unconstrained).
        environment: an ``env.yaml`` of world shapes (:func:`sysid.collision.load_environment`).
        collision: a collision YAML replacing or extending the robot's own shapes (``--collision``).
        package_dirs: folders holding the packages ``package://`` mesh URIs name (``--package-dir``).

    Returns:
        The design; its trajectory's ``source`` is the CSV written, so a recording made from the
        design in memory (:func:`sysid.acquisition.record_sim`) names and hashes that file.

    Raises:
        LimitViolationError: the trajectory violates a limit or collides and ``force`` is False
            (nothing written).
        SolverError: the trajectory does not excite (:func:`excitation_failures`) and ``force`` is
            False (nothing written).
    """
    if plot is not None and Path(plot).suffix.lower() != ".png":  # fail before the (long) design
        from sysid.errors import OutputPathError

        raise OutputPathError(f"--plot {plot}: expected a .png path, e.g. --plot traj.png")
    from sysid.collision import collision_geometry, load_environment

    from sysid.excitation.presets import default_preset

    preset = default_preset(robot) if preset is None else preset
    shapes, intended = load_environment(environment) if environment is not None else ([], [])
    geometry = collision_geometry(robot, shapes, collision, intended=intended, package_dirs=package_dirs)
    result = design_excitation(robot, preset, periods=periods, rate=rate, harmonics=harmonics, omega_f=omega_f,
                               window_s=window_s, seed=seed, time_limit_s=time_limit_s, max_iter=max_iter,
                               starts=starts, workers=workers,
                               clearance=clearance, collision=geometry)
    result = replace(result, geometry_inputs=(
        ("collision_file", None if collision is None else str(Path(collision).resolve())),
        ("package_dirs", [str(Path(d).resolve()) for d in package_dirs]),
        ("environment_file", None if environment is None else str(Path(environment).resolve()))))
    failures = excitation_failures(result)
    if failures and not force:
        from sysid.errors import SolverError

        raise SolverError(f"{result.preset} excitation does not excite ({'; '.join(failures)}); nothing written: "
                          "the limits leave no room to move (check --motors limits, --rate, --harmonics) or "
                          "write it anyway with --force")
    for line in failures:
        warnings.warn(f"written despite: {line}", stacklevel=2)
    csv_path, _ = write_excitation(result, output, force=force)
    result = replace(result, trajectory=result.trajectory.with_source(str(csv_path)))
    if plot is not None:
        from sysid.excitation.plot import save_plot

        save_plot(result, plot)
    return result


def _pct(value: float) -> str:
    return "  -" if not math.isfinite(value) else f"{100 * value:3.0f}%"


def _limited(usage: dict[str, float], limits: dict[str, float]) -> dict[str, float]:
    """A joint's usage fractions, NaN (printed "-") for a quantity without a finite limit."""
    bound = {"position": limits["upper"] - limits["lower"], "velocity": limits["velocity"],
             "acceleration": limits["acceleration"], "torque": limits["torque"]}
    return {k: v if math.isfinite(bound[k]) else math.nan for k, v in usage.items()}


def format_summary(result: ExcitationResult) -> str:
    """Human-readable text: timing, figures, per-joint peaks as a share of their limits."""
    s, tm = result.series, result.timing
    lines = [
        f"{result.robot}: preset {result.preset}, {len(result.joints)} joints, {tm.duration:.2f} s at {tm.rate:g} Hz "
        f"({result.trajectory.n_samples} samples)",
        f"series: omega_f {s.omega_f:g} rad/s, N {s.n_harmonics}, {tm.periods} periods of {tm.period:.3f} s from "
        f"t = {tm.series_offset:.3f} s; quintic windows {tm.series_offset:.3f} s / {tm.end_window_s:.3f} s, "
        "start and end at rest",
        f"condition number {result.quality.condition_number:.4g} (base regressor, unit-norm columns), "
        f"log det information {result.quality.log_det:.4g}",
    ]
    if result.optimization is not None:
        o = result.optimization
        lines.append(
            f"optimized from {result.started_from}: {o.initial.condition_number:.4g} -> {o.final.condition_number:.4g} "
            f"in {o.total_s:.1f} s ({o.iterations} iterations over {o.starts} starts, {o.status}; "
            f"limit {o.time_limit_s:g} s)"
        )
    width = max([5, *map(len, result.joints)])
    lines.append(f"{'joint':<{width}} {'q range [deg]':>17} {'pos':>5} {'vel':>5} {'acc':>5} {'torque':>6}"
                 "  (share of limit; - where there is none)")
    usage = result.limits.usage()
    for joint in result.joints:
        p, u = result.limits.peaks[joint], _limited(usage[joint], result.limits.limits[joint])
        lines.append(f"{joint:<{width}} {math.degrees(p['q_min']):8.1f},{math.degrees(p['q_max']):8.1f} "
                     f"{_pct(u['position']):>5} {_pct(u['velocity']):>5} {_pct(u['acceleration']):>5} "
                     f"{_pct(u['torque']):>6}")
    lines.append("limits: ok" if result.limits.ok else f"limits: {len(result.limits.violations)} violation(s)")
    if result.clearance is not None:
        lines.append(clearance_line(result))
    return "\n".join(lines)


def clearance_line(result: ExcitationResult) -> str:
    """The summary's clearance line: minimum, closest pair, pairs checked, the threshold and the verdict.

    The threshold is the optimiser's margin (one number, ``--clearance``); what was not checked
    is counted, and a geometry with nothing checked is never "ok".
    """
    c = result.clearance
    if c is None:
        return "clearance: not checked"
    pair, when = c.closest
    margin = "" if result.clearance_margin is None else f"optimiser margin = check threshold {1000 * c.threshold:.0f} mm, "
    where = f"min {1000 * c.min_clearance:.1f} mm ({pair} at t={when:.2f} s, " if pair else "no pair checked ("
    return f"clearance: {where}{len(c.pairs)} pairs, {margin}{len(c.unchecked)} unchecked): {c.verdict()}"
