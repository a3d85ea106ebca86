"""Optimised excitation: Fourier coefficients minimising the base-regressor condition number.

The problem (Swevers et al. 1997, Gautier & Khalil 1992)::

    min_{a, b, q0}  log κ(W_n(a, b, q0))
    s.t.            position, velocity, acceleration within (1 − margin)·limits
                    |τ_nominal(q, q̇, q̈)| ≤ (1 − margin)·τ_max          on a time grid
                    (optionally) the collision clearance on the same grid

* **Trajectory.** The windowed series of :mod:`sysid.excitation.window`, on a grid with
  ``samples_per_harmonic`` samples per period of the highest harmonic, over the start blend,
  one period (weighted P times: whole periods repeat exactly) and the end blend. Positions,
  velocities and accelerations are linear in the decision variables.
* **Objective and gradient.** κ(W_n) = sqrt(λ_max/λ_min) of the normalised information matrix
  A_n = W_nᵀW_n (:mod:`sysid.excitation.criteria`). ``log κ`` is not differentiable where the
  extreme eigenvalues are multiple — typical near an optimum — so the solver minimises a smooth
  spectral surrogate ``½[(1/p) log Σ λ_k^p + (1/p) log Σ λ_k^{−p}]`` (an upper bound of log κ
  tight to ``(log r)/p``, :func:`sysid.excitation.callbacks.spectral_objective`), with p = 12 and
  then, in a short **polish**, p = 48 (kept only where the exact κ improves). Value and exact
  gradient come from compiled kernels of the CasADi-symbolic regressor (one forward and one
  reverse sweep over the grid, :mod:`sysid.excitation.compiled_criterion`): ~2 ms for ever6's
  six paper joints, where the former CasADi graph took ~14 ms for the gradient alone.
* **Solver.** SLSQP (SciPy; dense SQP with BFGS): with 66–132 variables a dense method beats
  IPOPT's sparse KKT solves, which the dense torque rows made cost ~0.4 s per iteration
  (measured on ever6; 32–41 s per design before). One problem start is :mod:`sysid.excitation.nlp`.
* **Starts.** The initial series (the warm start: the paper preset where it exists) and
  ``starts − 1`` seeded blends of it with random series, optimised in forked worker processes
  (as many as usable cores), each with one BLAS thread. The best result by exact κ on the grid
  wins (ties: the earlier start), so the design does not depend on the number of workers.
* **Safety.** The result is re-checked on the export grid against the real limits and, if a
  sample slipped between grid points, shrunk by :func:`sysid.excitation.presets.shrink_to_limits`.
  The best iterate with satisfied constraints is kept, and the result is never worse than the
  (feasible) initial series.
* **Stopping rule.** ``max_iter`` iterations per start and stage (or SLSQP's tolerance), so a
  design is the same on every machine and every run (bit for bit: fixed seeds, one BLAS thread,
  deterministic kernels). The wall-time limit is only a safety cap: when it stops a start, or the
  whole design overruns it, a warning says so (the result then depends on the machine's speed).

CasADi is imported when :func:`optimize_series` first builds a robot's kernels.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from sysid.errors import InputError, SolverError
from sysid.excitation.clearance_constraint import ClearanceConstraint
from sysid.excitation.compiled_criterion import compiled_criterion
from sysid.excitation.criteria import ExcitationQuality, excitation_quality
from sysid.excitation.fourier import FourierSeries
from sysid.excitation.nlp import GridProblem, StartResult, solve_start
from sysid.excitation.presets import random_series, shrink_to_limits
from sysid.excitation.trajectory import at_rows, build_trajectory
from sysid.excitation.window import Timing, check_rows, trajectory_basis
from sysid.model.robot import RobotSpec
from sysid.regressor.base import BaseParameters
from sysid.regressor.regressor import Regressor
from sysid.threads import blas_threads, cap_workers, usable_cores

__all__ = ["OptimizationOptions", "OptimizationReport", "optimize_series", "optimization_grid", "default_max_iter",
           "ITERATION_BUDGET"]

#: Joint-iterations per start and stage of the default optimisation (:func:`default_max_iter`).
ITERATION_BUDGET = 360


def default_max_iter(dof: int) -> int:
    """Default iterations per start and stage for a robot of ``dof`` joints: 60 up to 6 joints,
    ``ITERATION_BUDGET // dof`` beyond (30 for 12), at least 15.

    An SLSQP iteration's cost grows with the series' size (11 variables per joint), so a fixed
    count made a 12-joint ever6 design run into the 60 s safety cap (58 s at 60 iterations:
    the cap, not the stopping rule, ended it, and the design depended on the machine). Measured
    on 2 cores at load 2.5: 30 iterations take 32 s for κ 4.62, 15 take 12 s for κ 4.99 (the
    paper preset's κ is 532.5); 6 joints keep the 60 iterations their designs were pinned with.
    """
    return int(min(60, max(15, ITERATION_BUDGET // max(int(dof), 1))))


@dataclass(frozen=True)
class OptimizationOptions:
    """Settings of the optimisation.

    Attributes:
        time_limit_s: wall-time safety limit of the whole optimisation (build, solve, check) [s]; it
            cuts the solve short with a warning (the stopping rule is ``max_iter`` and the solver's tolerance).
        margin: fraction of every limit kept free on the optimisation grid (0 <= margin < 0.5).
        samples_per_harmonic: grid samples per period of the highest harmonic (>= 8).
        optimize_offsets: also choose the offsets q0 (else keep the initial ones).
        sharpness: exponent p of the smooth spectral surrogate of log κ (>= 1).
        max_iter: solver iterations of the main stage of each start (with the tolerance, the stopping
            rule); :func:`sysid.excitation.design.design_excitation` passes :func:`default_max_iter`.
        polish_iter: solver iterations of the polish on a sharper surrogate (capped at ``max_iter``; 0: none).
        polish_sharpness: p of the polish (> sharpness; ``inf``: log κ itself).
        starts: starting points (the initial series, then seeded blends with random series; >= 1).
        seed: seed of the extra starts.
        workers: processes for the starts (None: the usable cores); the result does not depend on it.
    """

    time_limit_s: float = 60.0
    margin: float = 0.02
    samples_per_harmonic: int = 24
    optimize_offsets: bool = True
    sharpness: float = 12.0
    max_iter: int = 60
    polish_iter: int = 30
    polish_sharpness: float = 48.0
    starts: int = 2
    seed: int = 0
    workers: int | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.time_limit_s) and self.time_limit_s > 0.0):
            raise InputError(f"time limit must be > 0 s, got {self.time_limit_s!r}; pass e.g. --time-limit 60")
        if not (0.0 <= self.margin < 0.5):
            raise InputError(f"margin must be in [0, 0.5), got {self.margin!r}")
        if int(self.samples_per_harmonic) != self.samples_per_harmonic or self.samples_per_harmonic < 8:
            raise InputError(f"samples_per_harmonic must be a whole number >= 8, got {self.samples_per_harmonic!r}")
        if not (self.sharpness >= 1.0):
            raise InputError(f"sharpness must be >= 1, got {self.sharpness!r}")
        if int(self.max_iter) != self.max_iter or self.max_iter < 1:
            raise InputError(f"max_iter must be a whole number >= 1, got {self.max_iter!r}")
        if int(self.polish_iter) != self.polish_iter or self.polish_iter < 0:
            raise InputError(f"polish_iter must be a whole number >= 0, got {self.polish_iter!r}")
        if not (self.polish_sharpness > self.sharpness):
            raise InputError(f"polish_sharpness must exceed sharpness {self.sharpness!r}, got {self.polish_sharpness!r}")
        if int(self.starts) != self.starts or not 1 <= self.starts <= 64:
            raise InputError(f"starts must be a whole number in 1..64, got {self.starts!r}; pass e.g. --starts 2")
        if self.workers is not None and (int(self.workers) != self.workers or self.workers < 1):
            raise InputError(f"workers must be a whole number >= 1, got {self.workers!r}; pass e.g. --workers 2")


@dataclass(frozen=True)
class OptimizationReport:
    """How the optimisation went.

    Attributes:
        status: the solver's message for the chosen start (``time limit reached`` when the cap cut any start).
        iterations: solver iterations done, over all starts and stages.
        time_limit_s: the budget [s].
        build_s: time to build the problem [s].
        solve_s: time in the starts [s] (wall time, processes in parallel).
        total_s: total time including the final checks [s].
        initial: excitation figures of the initial series (export grid).
        final: excitation figures of the returned series (export grid).
        shrink_scale: amplitude factor the final safety check applied (1: none needed).
        kept_initial: True when the optimised series was not better than the initial one.
        n_variables: number of decision variables.
        n_grid: samples of the optimisation grid.
        starts: starting points optimised.
        chosen_start: index of the start whose result is returned (0: the initial series).
        start_condition_numbers: κ on the grid of each start's result.
        objective_history: surrogate objective (≈ log κ, an upper bound) at each solver iteration of
            the chosen start (main stage, then polish).
        history_times_s: time since the start [s] of each entry of ``objective_history``.
    """

    status: str
    iterations: int
    time_limit_s: float
    build_s: float
    solve_s: float
    total_s: float
    initial: ExcitationQuality
    final: ExcitationQuality
    shrink_scale: float
    kept_initial: bool
    n_variables: int
    n_grid: int
    starts: int = 1
    chosen_start: int = 0
    start_condition_numbers: tuple[float, ...] = ()
    objective_history: tuple[float, ...] = field(default=(), repr=False)
    history_times_s: tuple[float, ...] = field(default=(), repr=False)

    def __post_init__(self) -> None:
        if self.iterations < 0 or self.total_s < 0.0:
            raise InputError("optimisation report: iterations and times must be >= 0")

    @property
    def hit_time_limit(self) -> bool:
        """Whether the optimisation stopped on the wall-time limit."""
        return self.status == "time limit reached"

    def to_dict(self, history: bool = False) -> dict:
        """JSON-friendly summary; with ``history`` also exp(surrogate) per iteration (≈ κ, an upper bound)."""
        extra = {"kappa_surrogate_per_iteration": [math.exp(v) for v in self.objective_history],
                 "iteration_times_s": list(self.history_times_s)} if history else {}
        return {**extra, "solver": "slsqp (scipy), compiled criterion and torque kernels", "status": self.status,
                "iterations": self.iterations,
                "hit_time_limit": self.hit_time_limit, "time_limit_s": self.time_limit_s,
                "build_s": self.build_s, "solve_s": self.solve_s, "total_s": self.total_s,
                "initial_condition_number": self.initial.condition_number,
                "final_condition_number": self.final.condition_number,
                "initial_log_det_information": self.initial.log_det,
                "final_log_det_information": self.final.log_det,
                "improvement_factor": self.initial.condition_number / self.final.condition_number,
                "shrink_scale": self.shrink_scale, "kept_initial": self.kept_initial,
                "n_variables": self.n_variables, "n_grid": self.n_grid,
                "starts": self.starts, "chosen_start": self.chosen_start,
                "start_condition_numbers_grid": list(self.start_condition_numbers)}


def optimization_grid(timing: Timing, n_harmonics: int, per_harmonic: int) -> tuple[np.ndarray, np.ndarray]:
    """The optimisation grid: start blend, one period, end blend, at about one spacing h.

    Args:
        timing: the time layout.
        n_harmonics: N.
        per_harmonic: samples per period of the highest harmonic (h = period / (per_harmonic·N)).

    Returns:
        t (M,) times [s] and w (M,) weights [1]: each sample's share of the exported samples in
        units of h — P for the period samples (whole periods repeat), about 1 in the blends.
    """
    m_period = per_harmonic * n_harmonics
    h = timing.period / m_period
    k1 = max(4, math.ceil(timing.series_offset / h))
    k3 = max(4, math.ceil(timing.end_window_s / h))
    t1 = np.linspace(0.0, timing.series_offset, k1, endpoint=False)
    t2 = timing.series_offset + np.arange(m_period) * h
    t3 = timing.series_end + np.linspace(0.0, timing.end_window_s, k3 + 1)[1:]
    w = np.concatenate([np.full(k1, timing.series_offset / k1 / h), np.full(m_period, float(timing.periods)),
                        np.full(k3, timing.end_window_s / k3 / h)])
    return np.concatenate([t1, t2, t3]), w


def _starts(robot: RobotSpec, timing: Timing, initial: FourierSeries, regressor: Regressor, count: int,
            seed: int) -> list[np.ndarray]:
    """The starting points: the initial series, then blends of it with seeded random series (same offsets).

    Start k >= 1 is ``½·initial + ½·random(seed + k)`` (amplitudes; the initial's offsets), shrunk
    into the limits, so every start is safe and the set is the same on every run.
    """
    out = [initial.vector().reshape(-1)]
    rows = check_rows(timing, initial.n_harmonics)  # torque on the design's check grid
    for k in range(1, count):
        other = random_series(robot, initial.n_harmonics, initial.omega_f, seed=seed + k)
        mixed = FourierSeries(initial.omega_f, 0.5 * (initial.a + other.a), 0.5 * (initial.b + other.b), initial.q0)
        out.append(shrink_to_limits(robot, mixed, timing, regressor, rows=rows)[0].vector().reshape(-1))
    return out


_TASK: dict = {}  # what forked worker processes inherit: the problem and the stage settings


def _run_start(index: int) -> StartResult:
    task = _TASK
    with blas_threads(1):  # the same sums in every process: bit-identical results, no over-subscription
        return solve_start(task["problem"], task["starts"][index], *task["settings"])


def _worker_signals() -> None:
    """In a start's pool worker: SIGTERM ends it silently (the pool's shutdown sends it; the CLI's
    handler, inherited by the fork, would print a KeyboardInterrupt traceback), Ctrl-C is the parent's."""
    import signal

    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _run_starts(problem: GridProblem, starts: list[np.ndarray], settings: tuple, workers: int) -> list[StartResult]:
    """Every start, in ``workers`` forked processes where the platform forks, else one after the other.

    Each start is deterministic and independent, so the results do not depend on ``workers``.
    """
    import multiprocessing as mp

    import scipy.optimize  # noqa: F401 - imported once here, not in every forked worker (~0.5 s each)

    _TASK.update(problem=problem, starts=starts, settings=settings)
    try:
        if workers > 1 and len(starts) > 1 and "fork" in mp.get_all_start_methods():
            from sysid.threads import usable_cores

            with mp.get_context("fork").Pool(min(workers, len(starts), usable_cores()),
                                             initializer=_worker_signals) as pool:
                return pool.map(_run_start, range(len(starts)), chunksize=1)
        return [_run_start(i) for i in range(len(starts))]
    finally:
        _TASK.clear()


def optimize_series(robot: RobotSpec, timing: Timing, initial: FourierSeries, regressor: Regressor,
                    base: BaseParameters, options: OptimizationOptions | None = None,
                    started_at: float | None = None,
                    clearance: ClearanceConstraint | None = None) -> tuple[FourierSeries, OptimizationReport]:
    """Minimise the condition number of the stacked base regressor under the robot's limits.

    Args:
        robot: the robot; its identified joints are the series' joints.
        timing: the time layout (ω_f, periods, window, rate) — kept fixed.
        initial: starting series (its N and ω_f are kept); should respect the limits. It is the
            first start (the warm start, e.g. the paper preset); ``options.starts - 1`` more are
            blends of it with seeded random series.
        regressor: the robot's standard regressor (its friction model is used).
        base: the base parameters of that regressor.
        options: settings; defaults when None.
        started_at: ``time.perf_counter()`` value the time limit counts from (default: now),
            so that a caller's set-up counts against the budget.
        clearance: keep this clearance between the robot's checked collision pairs on the grid
            (:mod:`sysid.excitation.clearance_constraint`); None: no collision constraint.

    Returns:
        The optimised series and the report. The series respects every limit on the export grid.

    Raises:
        SolverError: no safe series was found.
    """
    options = options or OptimizationOptions()
    start = time.perf_counter() if started_at is None else float(started_at)
    n, n_h = robot.dof, initial.n_harmonics
    if initial.n_joints != n or abs(initial.omega_f - timing.omega_f) > 1e-12 * timing.omega_f:
        raise InputError(f"initial series has {initial.n_joints} joints at {initial.omega_f:g} rad/s; the robot has "
                         f"{n} joints and the timing {timing.omega_f:g} rad/s")
    rows = check_rows(timing, n_h)  # torque and quality on the design's check grid
    initial_quality = excitation_quality(regressor, base, build_trajectory(initial, timing, robot.joints, rows))

    t, weight = optimization_grid(timing, n_h, int(options.samples_per_harmonic))
    lim = robot.limit_arrays()
    keep = 1.0 - options.margin
    centre = 0.5 * (lim["lower"] + lim["upper"])
    half = 0.5 * (lim["upper"] - lim["lower"])
    lo_q = np.where(np.isfinite(half), centre - keep * half, -np.inf)
    hi_q = np.where(np.isfinite(half), centre + keep * half, np.inf)
    upper = np.column_stack([hi_q] + [keep * lim[k] for k in ("velocity", "acceleration", "torque")])
    lower = np.column_stack([lo_q] + [-keep * lim[k] for k in ("velocity", "acceleration", "torque")])
    with blas_threads(1):
        kernels = compiled_criterion(regressor, base)
    problem = GridProblem(robot, kernels, trajectory_basis(timing, n_h, t), weight, lower, upper, options.margin,
                          not options.optimize_offsets,
                          clearance if clearance is not None and clearance.model.n_pairs else None)
    starts = _starts(robot, timing, initial, regressor, int(options.starts), int(options.seed))
    reserve = max(0.5, min(0.08 * options.time_limit_s, 3.0))  # for the final checks on the export grid
    deadline = start + options.time_limit_s - reserve
    polish = min(int(options.polish_iter), int(options.max_iter))
    settings = (options.sharpness, int(options.max_iter), options.polish_sharpness, polish, start, deadline)
    build_s = time.perf_counter() - start
    solve_start_t = time.perf_counter()
    workers = usable_cores() if options.workers is None else cap_workers(options.workers)
    results = _run_starts(problem, starts, settings, workers)
    solve_s = time.perf_counter() - solve_start_t
    # the best start by exact κ on the grid (ties: the earlier start), feasible ones first
    order = sorted(range(len(results)), key=lambda i: (not results[i].feasible, results[i].log_kappa, i))
    chosen = results[order[0]]
    n_iter = sum(r.iterations for r in results)
    status = ("time limit reached" if any(r.status == "time limit reached" for r in results) else chosen.status)
    history = [(v, at, None) for v, at in chosen.history]

    best_series = (FourierSeries.from_vector(timing.omega_f, chosen.x.reshape(n, 2 * n_h + 1)) if chosen.feasible
                   else initial)
    safe, trajectory, report, scale = shrink_to_limits(robot, best_series, timing, regressor, rows=rows)
    final_quality = excitation_quality(regressor, base, at_rows(trajectory, rows)) if report.ok else None
    kept_initial = final_quality is None or not (final_quality.condition_number < initial_quality.condition_number)
    if kept_initial:
        safe, trajectory, report, scale = shrink_to_limits(robot, initial, timing, regressor, rows=rows)
        if not report.ok:
            raise SolverError(
                f"no safe excitation found for {robot.name!r}: even the initial series scaled by {scale:.3g} violates "
                f"{report.lines()[0]}; relax the limits or lower the amplitudes"
            )
        final_quality = excitation_quality(regressor, base, at_rows(trajectory, rows))
    total_s = time.perf_counter() - start
    if status == "time limit reached":
        warnings.warn(f"excitation optimisation cut short by the {options.time_limit_s:g} s time limit after {n_iter} "
                      f"iterations over {len(results)} starts (limit {options.max_iter} per start and stage): the "
                      "result depends on this machine's speed; raise --time-limit (or lower --max-iter) for a "
                      "reproducible design", stacklevel=2)
    if total_s > options.time_limit_s:
        warnings.warn(f"excitation optimisation took {total_s:.1f} s, over its {options.time_limit_s:g} s time "
                      "limit (the last iteration and the final limit checks)", stacklevel=2)
    return safe, OptimizationReport(
        status=status, iterations=n_iter, time_limit_s=options.time_limit_s, build_s=build_s, solve_s=solve_s,
        total_s=total_s, initial=initial_quality, final=final_quality, shrink_scale=scale,
        kept_initial=kept_initial, n_variables=problem.n_variables, n_grid=problem.n_grid,
        starts=len(results), chosen_start=order[0],
        start_condition_numbers=tuple(math.exp(r.log_kappa) for r in results),
        objective_history=tuple(h[0] for h in history), history_times_s=tuple(h[1] for h in history),
    )
