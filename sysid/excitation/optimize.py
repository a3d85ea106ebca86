"""Optimised excitation: Fourier coefficients minimising the base-regressor condition number.

The problem (Swevers et al. 1997, Gautier & Khalil 1992), solved with CasADi + IPOPT::

    min_{a, b, q0}  log κ(W_n(a, b, q0))
    s.t.            position, velocity, acceleration within (1 − margin)·limits
                    |τ_nominal(q, q̇, q̈)| ≤ (1 − margin)·τ_max          on a time grid

* **Trajectory.** The windowed series of :mod:`sysid.excitation.window`, on a grid with
  ``samples_per_harmonic`` samples per period of the highest harmonic, over the start blend,
  one period (weighted P times: whole periods repeat exactly) and the end blend. Positions,
  velocities and accelerations are linear in the decision variables.
* **Regressor.** The CasADi-symbolic regressor :class:`sysid.regressor.symbolic.SymbolicRegressor`
  (exact derivatives), restricted to the base columns and mapped over the grid. Why not a
  ``casadi.Callback`` around pinocchio with finite differences — measured for ever6 (66
  variables, 241 grid samples, one core): one pinocchio sweep of W and τ takes 2.8 ms, so a
  forward-difference gradient plus constraint Jacobian costs 67 sweeps ≈ 185 ms per
  iteration, with step-size-dependent error; the symbolic route takes ≈ 14 ms for the exact
  gradient (reverse AD) and ≈ 53 ms for the exact constraint Jacobian, and it matches
  pinocchio to round-off (tests: 1e-10).
* **Torque constraints.** A Callback (:func:`sysid.excitation.callbacks.torque_constraint`)
  whose Jacobian is the chain rule through pinocchio's analytic RNEA derivatives plus the
  friction terms — exact, and ~1 ms per Jacobian instead of CasADi differentiating the symbolic
  torque with respect to all variables (~0.5 s for a 6-DOF chain).
* **Objective.** κ(W_n) = sqrt(λ_max/λ_min) of the normalised information matrix
  A_n = W_nᵀW_n (:mod:`sysid.excitation.criteria`). ``log κ`` is not differentiable where
  the extreme eigenvalues are multiple — typical near an optimum — so IPOPT minimises a
  smooth spectral surrogate: ``½[(1/p) log Σ λ_k^p + (1/p) log Σ λ_k^{−p}]``, an upper bound
  of log κ tight to ``(log r)/p``. A small ``casadi.Callback`` evaluates it and its exact
  gradient ``Σ_k w_k v_k v_kᵀ/λ_k`` from an eigen-decomposition of the r × r matrix A_n
  (CasADi has no symbolic eigensolver for r = 46); CasADi chains it to the coefficients.
* **Clearance.** Optionally, one soft-minimum distance constraint per grid sample over the
  robot's checked collision pairs (:mod:`sysid.excitation.clearance_constraint`), with its
  exact gradient from coal's closest points and pinocchio's joint Jacobians.
* **Safety.** The result is re-checked on the export grid against the real limits and, if a
  sample slipped between grid points, shrunk by :func:`sysid.excitation.presets.shrink_to_limits`.
  The best iterate with satisfied constraints is kept, and the result is never worse than the
  (feasible) initial series.
* **Stopping rule.** IPOPT stops on ``max_iter`` or its tolerance, so a design is the same on
  every machine and every run. The wall-time limit is only a safety cut: when it stops the
  solver first, or the whole design overruns it, a warning says so (the result then depends on
  the machine's speed).

CasADi is imported when :func:`optimize_series` runs.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from sysid.errors import InputError, SolverError
from sysid.excitation.callbacks import iteration_recorder, objective_callback, torque_constraint
from sysid.excitation.clearance_constraint import ClearanceConstraint, clearance_callback
from sysid.excitation.criteria import ExcitationQuality, excitation_quality
from sysid.excitation.fourier import FourierSeries
from sysid.excitation.limits import nominal_torque_partials
from sysid.excitation.presets import shrink_to_limits
from sysid.excitation.trajectory import build_trajectory
from sysid.excitation.window import Timing, trajectory_basis
from sysid.model.robot import RobotSpec
from sysid.regressor.base import BaseParameters
from sysid.regressor.regressor import Regressor

__all__ = ["OptimizationOptions", "OptimizationReport", "optimize_series", "optimization_grid"]


@dataclass(frozen=True)
class OptimizationOptions:
    """Settings of the optimisation.

    Attributes:
        time_limit_s: wall-time safety limit of the whole optimisation (build, solve, check) [s]; it
            cuts the solve short with a warning (the stopping rule is ``max_iter`` and IPOPT's tolerance).
        margin: fraction of every limit kept free on the optimisation grid (0 <= margin < 0.5).
        samples_per_harmonic: grid samples per period of the highest harmonic (>= 8).
        optimize_offsets: also choose the offsets q0 (else keep the initial ones).
        sharpness: exponent p of the smooth spectral surrogate of log κ (>= 1).
        max_iter: IPOPT iteration limit.
    """

    time_limit_s: float = 60.0
    margin: float = 0.02
    samples_per_harmonic: int = 24
    optimize_offsets: bool = True
    sharpness: float = 12.0
    max_iter: int = 500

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


@dataclass(frozen=True)
class OptimizationReport:
    """How the optimisation went.

    Attributes:
        status: IPOPT's return status (e.g. ``Solve_Succeeded``, ``Maximum_WallTime_Exceeded``).
        iterations: IPOPT iterations done.
        time_limit_s: the budget [s].
        build_s: time to build the problem [s].
        solve_s: time in IPOPT [s].
        total_s: total time including the final checks [s].
        initial: excitation figures of the initial series (export grid).
        final: excitation figures of the returned series (export grid).
        shrink_scale: amplitude factor the final safety check applied (1: none needed).
        kept_initial: True when the optimised series was not better than the initial one.
        n_variables: number of decision variables.
        n_grid: samples of the optimisation grid.
        objective_history: surrogate objective (≈ log κ, an upper bound) at each IPOPT iteration.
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
        return {**extra, "solver": "ipopt (casadi)", "status": self.status, "iterations": self.iterations,
                "hit_time_limit": self.hit_time_limit, "time_limit_s": self.time_limit_s,
                "build_s": self.build_s, "solve_s": self.solve_s, "total_s": self.total_s,
                "initial_condition_number": self.initial.condition_number,
                "final_condition_number": self.final.condition_number,
                "initial_log_det_information": self.initial.log_det,
                "final_log_det_information": self.final.log_det,
                "improvement_factor": self.initial.condition_number / self.final.condition_number,
                "shrink_scale": self.shrink_scale, "kept_initial": self.kept_initial,
                "n_variables": self.n_variables, "n_grid": self.n_grid}


class _NoTime(Exception):
    """The time limit ran out during the set-up: no solve, the initial series is kept (with a warning)."""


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


def optimize_series(robot: RobotSpec, timing: Timing, initial: FourierSeries, regressor: Regressor,
                    base: BaseParameters, options: OptimizationOptions | None = None,
                    started_at: float | None = None,
                    clearance: ClearanceConstraint | None = None) -> tuple[FourierSeries, OptimizationReport]:
    """Minimise the condition number of the stacked base regressor under the robot's limits.

    Args:
        robot: the robot; its identified joints are the series' joints.
        timing: the time layout (ω_f, periods, window, rate) — kept fixed.
        initial: starting series (its N and ω_f are kept); should respect the limits.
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
        SolverError: IPOPT failed without producing any usable iterate, or no safe series was found.
    """
    import casadi as ca

    from sysid.regressor.symbolic import SymbolicRegressor

    options = options or OptimizationOptions()
    start = time.perf_counter() if started_at is None else float(started_at)
    n, n_h = robot.dof, initial.n_harmonics
    n_c = 2 * n_h + 1
    if initial.n_joints != n or abs(initial.omega_f - timing.omega_f) > 1e-12 * timing.omega_f:
        raise InputError(f"initial series has {initial.n_joints} joints at {initial.omega_f:g} rad/s; the robot has "
                         f"{n} joints and the timing {timing.omega_f:g} rad/s")
    initial_quality = excitation_quality(regressor, base, build_trajectory(initial, timing, robot.joints))

    t, weight = optimization_grid(timing, n_h, int(options.samples_per_harmonic))
    m = t.size
    bq, bdq, bddq = (ca.DM(b) for b in trajectory_basis(timing, n_h, t))
    x = ca.MX.sym("x", n_c * n)
    c = ca.reshape(x, n_c, n)  # column i: joint i's [a, b, q0]
    q, dq, ddq = bq @ c, bdq @ c, bddq @ c  # (M, n)

    sym = SymbolicRegressor(robot, regressor.friction)
    qs, dqs, ddqs = (ca.SX.sym(s, n) for s in ("q", "dq", "ddq"))
    ws = ca.SX.sym("w")
    y_full = ca.horzcat(sym.inertial(qs, dqs, ddqs), sym.friction_columns(dqs, ddqs))
    y_base = y_full[:, [int(k) for k in base.base_index]]
    sample = ca.Function("sample", [qs, dqs, ddqs, ws], [ca.sqrt(ws) * y_base.T])
    wt = sample.map(m)(q.T, dq.T, ddq.T, ca.DM(weight).T)  # (r, n·M); serial map: "thread" measured slower
    info = wt @ wt.T
    d = 1.0 / ca.sqrt(ca.diag(info))
    info_n = info * (d @ d.T)
    objective = objective_callback(ca, base.rank, options.sharpness)
    f = objective(info_n)
    phi = regressor.nominal()
    torque = torque_constraint(ca, lambda *s: regressor.torque(*s, phi),
                               lambda *s: nominal_torque_partials(regressor, *s), trajectory_basis(timing, n_h, t), n)

    lim = robot.limit_arrays()
    keep = 1.0 - options.margin
    centre = 0.5 * (lim["lower"] + lim["upper"])
    half = 0.5 * (lim["upper"] - lim["lower"])
    lo_q = np.where(np.isfinite(half), centre - keep * half, -np.inf)
    hi_q = np.where(np.isfinite(half), centre + keep * half, np.inf)
    g = ca.vertcat(ca.vec(q), ca.vec(dq), ca.vec(ddq), torque(x))
    rep = lambda v: np.repeat(np.asarray(v, dtype=float), m)  # noqa: E731 - column-major (M, n) vec
    lbg = np.concatenate([rep(lo_q), rep(-keep * lim["velocity"]), rep(-keep * lim["acceleration"]),
                          rep(-keep * lim["torque"])])
    ubg = np.concatenate([rep(hi_q), rep(keep * lim["velocity"]), rep(keep * lim["acceleration"]),
                          rep(keep * lim["torque"])])
    clearance_fn = None
    if clearance is not None and clearance.model.n_pairs:
        clearance_fn = clearance_callback(ca, robot, clearance, trajectory_basis(timing, n_h, t)[0])
        g = ca.vertcat(g, clearance_fn(x))
        lbg = np.concatenate([lbg, np.full(m, clearance.margin)])
        ubg = np.concatenate([ubg, np.full(m, np.inf)])
    x0 = initial.vector().reshape(-1)  # row-major (n, n_c) == column-major (n_c, n)
    lbx, ubx = np.full(x.numel(), -np.inf), np.full(x.numel(), np.inf)
    if not options.optimize_offsets:
        fixed = np.arange(n) * n_c + (n_c - 1)
        lbx[fixed] = ubx[fixed] = x0[fixed]

    history: list[tuple[float, float, np.ndarray, float]] = []  # (objective, violation, x, time) per iteration
    probe = ca.Function("probe", [x], [f, g])
    reserve = max(0.5, min(0.08 * options.time_limit_s, 3.0))  # for the final checks on the export grid
    deadline = start + options.time_limit_s - reserve

    # constraint violation relative to each bound's size (units differ: rad, rad/s, N·m)
    size = np.maximum(np.where(np.isfinite(lbg), np.abs(lbg), 0.0), np.where(np.isfinite(ubg), np.abs(ubg), 0.0))
    size = np.where(size > 0.0, size, 1.0)

    def violation(gv: np.ndarray) -> float:
        return float(max(np.max((lbg - gv) / size, initial=0.0), np.max((gv - ubg) / size, initial=0.0)))

    iterations = iteration_recorder(ca, x.numel(), g.numel(), history, violation, start, deadline)
    solver = ca.nlpsol("excite", "ipopt", {"x": x, "f": f, "g": g}, {
        "ipopt.hessian_approximation": "limited-memory",
        "ipopt.max_wall_time": max(1.0, deadline - time.perf_counter()),
        "ipopt.max_iter": int(options.max_iter),
        "ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False,
        "ipopt.tol": 1e-6, "ipopt.acceptable_tol": 1e-4,
        "ipopt.mu_strategy": "adaptive",
        "iteration_callback": iterations,
    })
    build_s = time.perf_counter() - start
    solve_start = time.perf_counter()
    status, n_iter = "time limit reached", 0  # the safety cut before the solve keeps the initial series
    try:
        if time.perf_counter() > deadline - 1.0:
            raise _NoTime
        solution = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        stats = solver.stats()
        status = str(stats.get("return_status", "unknown"))
        if iterations.stopped or status == "Maximum_WallTime_Exceeded":
            status = "time limit reached"
        n_iter = int(stats.get("iter_count", len(history)))
        fx, gx = probe(solution["x"])
        history.append((float(fx), violation(np.array(gx).ravel()), np.array(solution["x"]).ravel(),
                        time.perf_counter() - start))
    except _NoTime:
        pass
    except RuntimeError as exc:  # IPOPT errors surface as RuntimeError
        status, n_iter = f"error: {str(exc).splitlines()[0]}", len(history)
    solve_s = time.perf_counter() - solve_start

    # best iterate within the grid limits; a violation up to a quarter of the margin is still
    # inside the real limits (IPOPT's iterates satisfy inequalities only up to its tolerance)
    feasible = [h for h in history if h[1] <= 0.25 * options.margin]
    best_series = initial
    if feasible:
        best = min(feasible, key=lambda h: h[0])
        best_series = FourierSeries.from_vector(timing.omega_f, best[2].reshape(n, n_c))
    safe, trajectory, report, scale = shrink_to_limits(robot, best_series, timing, regressor)
    final_quality = excitation_quality(regressor, base, trajectory) if report.ok else None
    kept_initial = final_quality is None or not (final_quality.condition_number < initial_quality.condition_number)
    if kept_initial:
        safe, trajectory, report, scale = shrink_to_limits(robot, initial, timing, regressor)
        if not report.ok:
            raise SolverError(
                f"no safe excitation found for {robot.name!r}: even the initial series scaled by {scale:.3g} violates "
                f"{report.lines()[0]}; relax the limits or lower the amplitudes"
            )
        final_quality = excitation_quality(regressor, base, trajectory)
    total_s = time.perf_counter() - start
    if status == "time limit reached":
        warnings.warn(f"excitation optimisation cut short by the {options.time_limit_s:g} s time limit after {n_iter} "
                      f"of {options.max_iter} iterations: the result depends on this machine's speed; raise "
                      "--time-limit (or lower --max-iter) for a reproducible design", stacklevel=2)
    if total_s > options.time_limit_s:
        warnings.warn(f"excitation optimisation took {total_s:.1f} s, over its {options.time_limit_s:g} s time "
                      "limit (the last iteration and the final limit checks)", stacklevel=2)
    return safe, OptimizationReport(
        status=status, iterations=n_iter, time_limit_s=options.time_limit_s, build_s=build_s, solve_s=solve_s,
        total_s=total_s, initial=initial_quality, final=final_quality, shrink_scale=scale,
        kept_initial=kept_initial, n_variables=int(x.numel()), n_grid=m,
        objective_history=tuple(h[0] for h in history), history_times_s=tuple(h[3] for h in history),
    )
