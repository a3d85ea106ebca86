"""``sysid fit --method idim-iv|didim``: the least-squares fit refined on closed-loop simulations.

Both methods start from the least-squares fit :func:`sysid.estimation.identify` made (its
cut-off, prior weight, bounds, friction terms and consistency step are kept), read the
training logs into memory, and iterate with the run replayed in closed loop on the current
estimate (:mod:`sysid.pipeline.closed_loop`); the linear algebra is
:mod:`sysid.estimation.instruments`. Each iterate is a full bounded fit with the LMI
consistency step (:func:`sysid.estimation.fit.fit_normal_equations`), so every estimate is
physically consistent when the least-squares one was asked to be.

* **IDIM-IV**: ``φ_{k+1}`` = the IV fit with instruments simulated on ``φ_k``; stops when the
  predicted torque changes by less than ``tol`` (relative RMS,
  :func:`sysid.estimation.instruments.torque_change`).
  Assumes: the closed loop the log was made with is known (recorded, or given), the
  simulated states are close enough to the real ones to be correlated with them, and the
  noise of the measured states and torque is independent of the reference (no feedback of
  the noise into the instruments: they are simulated).
* **DIDIM**: Gauss-Newton on the output error ``J(φ) = Σ‖τ − τ_s(φ)‖²`` between the measured
  torque and the simulated motor torque, with the Jacobian approximated by the simulated
  regressor; a step that does not decrease J is halved (at most ``_HALVINGS`` times; the
  convex combination of two consistent estimates is consistent). Stops when a step changes the
  predicted torque by less than ``tol`` or lowers J by less than ``cost_tol``, or when even the
  shortest step leaves J flat (within ``cost_tol``): stationary.
  Assumes: the controller is the one the robot ran (else J measures the assumed loop), the
  measurement noise is on the torque (output error), and the start is in the basin of the
  optimum (the least-squares fit is).

A method that stops without converging (iterations exhausted, a replay that diverged, or DIDIM's
line search finding no decrease where J is not flat) keeps its last iterate, says so in
params.json (``fit.method.converged`` false) and ``sysid fit`` exits 3.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from sysid.errors import InputError, SolverError
from sysid.estimation.accumulate import check_dataset, uniform_dt
from sysid.estimation.fit import FitResult, fit_normal_equations, metrics_of
from sysid.estimation.instruments import (Processed, iv_normal_equations, measured_normal_equations, output_error,
                                          processed, simulated_normal_equations, torque_change)
from sysid.model.physical import link_consistency
from sysid.pipeline.closed_loop import LoopSpec, loop_of, parse_controller_gains, simulate_run
from sysid.pipeline.method_options import METHODS, MethodOptions
from sysid.regressor.regressor import Regressor
from sysid.signals.filtering import Preprocessing, differentiate, lowpass

__all__ = ["METHODS", "MethodOptions", "refine_fit"]

_HALVINGS = 5
_PRE_KEYS = ("cutoff_hz", "order", "decimate", "velocity", "trim_s", "torque")


@dataclass(frozen=True, eq=False)
class _Run:
    """One log in memory, its loop, its reference and its measured samples."""

    where: str
    t: np.ndarray
    q_ref: np.ndarray
    dq_ref: np.ndarray
    loop: LoopSpec
    spec: Preprocessing
    dt: float
    measured: Processed


def _read(path: Path, settings, joints: tuple[str, ...]):
    if settings.source is not None:
        blocks = settings.source.chunks(path, 50_000)
    else:
        from sysid.dataset import iter_dataset_chunks

        blocks = iter_dataset_chunks(path, 50_000)
    parts, meta = [], None
    for block in blocks:
        if block.n_samples == 0:
            continue
        meta = block.metadata if meta is None else meta
        parts.append(check_dataset(block, joints, str(path)))
    if not parts:
        raise InputError(f"{path}: no samples; record longer")
    cat = {k: np.concatenate([getattr(p, k) for p in parts]) for k in ("t", "q", "dq", "tau")}
    for k in ("q_ref", "dq_ref"):
        cat[k] = (np.concatenate([getattr(p, k) for p in parts])
                  if all(getattr(p, k) is not None for p in parts) else None)
    return cat, dict(meta or {})


def _spec(info: dict) -> Preprocessing:
    """The fit's preprocessing, its delay of the torque behind the kinematics included."""
    pre = info["preprocessing"]
    return Preprocessing(**{k: pre[k] for k in _PRE_KEYS}, delay_s=float(pre.get("delay_s", 0.0)))


def _runs(regressor: Regressor, files: Sequence[Path], infos: Sequence[dict], settings, options: MethodOptions,
          closed_loop: bool) -> list[_Run]:
    joints = tuple(regressor.robot.joints)
    given = parse_controller_gains(options.controller_gains, joints) if options.controller_gains else None
    runs = []
    for path, info in zip(files, infos):
        data, meta = _read(Path(path), settings, joints)
        dt = uniform_dt(data["t"], str(path))
        spec = _spec(info)
        measured = processed(regressor, data["t"], data["q"], data["dq"], data["tau"], spec, dt)
        loop = loop_of(meta, dt, given, str(path), options.method) if closed_loop else None
        if data["q_ref"] is not None and (loop is None or loop.source == "recorded" or given is None):
            q_ref, dq_ref = data["q_ref"], data["dq_ref"]
        else:  # no recorded reference: the loop tracks the recorded positions, low-passed as the fit's
            q_ref = lowpass(data["q"], spec, dt)
            dq_ref = differentiate(q_ref, dt)
        runs.append(_Run(str(path), data["t"], q_ref, dq_ref, loop, spec, dt, measured))
    return runs


def _simulate(regressor: Regressor, runs: list[_Run], phi: np.ndarray) -> list[Processed]:
    out = []
    for run in runs:
        q_s, dq_s = simulate_run(regressor, phi, run.t, run.q_ref, run.dq_ref, run.loop)
        # the simulated torque is not used: only the simulated states' regressor (instruments, DIDIM's Jacobian)
        out.append(processed(regressor, run.t, q_s, dq_s, np.zeros_like(q_s), run.spec, run.dt))
    return out


def _say(line: str, progress: bool) -> None:
    if progress:
        sys.stderr.write(f"sysid fit: {line}\n")
        sys.stderr.flush()


def _fit(result: FitResult, ne) -> FitResult:
    return fit_normal_equations(result.regressor, ne, result.bounds, result.options, base=result.base)


def _iv(result: FitResult, runs: list[_Run], options: MethodOptions, total, progress: bool):
    reg = result.regressor
    measured = [r.measured for r in runs]
    phi, fit, history, converged = result.phi, result, [], False
    for k in range(1, options.max_iterations + 1):
        began = time.perf_counter()
        try:
            simulated = _simulate(reg, runs, phi)
        except SolverError as exc:  # the last finite iterate is kept, and said not converged
            _say(f"idim-iv iteration {k}: {exc}", progress)
            return fit, phi, history, False, str(exc)
        fit = _fit(result, iv_normal_equations(reg, measured, simulated))
        change = torque_change(total, fit.phi, phi)
        history.append({"iteration": k, "torque_change": change, "rmse_total": metrics_of(total, fit.phi).rmse_total})
        _say(f"idim-iv iteration {k}: predicted torque changed {100 * change:.3g} %, train RMSE "
             f"{history[-1]['rmse_total']:.4g} N·m ({time.perf_counter() - began:.1f} s)", progress)
        phi = fit.phi
        if change < options.tol:
            converged = True
            break
    return fit, phi, history, converged, ("torque change below tolerance" if converged
                                          else f"{options.max_iterations} iterations without converging")


def _line_search(reg: Regressor, runs: list[_Run], measured: list[Processed], phi: np.ndarray, cost: float,
                 candidate: np.ndarray):
    """The longest of the steps 1, 1/2, ... 1/2^_HALVINGS toward ``candidate`` that decreases the output
    error: (φ, its simulation, its cost, step), or (None, None, the last trial's cost, 0) when none does."""
    step, trial_cost = 1.0, cost
    for _ in range(_HALVINGS + 1):
        trial = phi + step * (candidate - phi)
        try:
            trial_sim = _simulate(reg, runs, trial)
        except SolverError:  # a diverging replay: a step too long
            step, trial_cost = 0.5 * step, math.inf
            continue
        trial_cost = output_error(reg, measured, trial_sim, trial)
        if trial_cost < cost:
            return trial, trial_sim, trial_cost, step
        step *= 0.5
    return None, None, trial_cost, 0.0


def _didim(result: FitResult, runs: list[_Run], options: MethodOptions, total, progress: bool):
    reg = result.regressor
    measured = [r.measured for r in runs]
    phi, fit = result.phi, result
    sim = _simulate(reg, runs, phi)  # a replay diverging from the start: the method cannot begin (exit 2)
    cost = output_error(reg, measured, sim, phi)
    history = [{"iteration": 0, "cost": cost, "step": 0.0, "torque_change": 0.0}]
    _say(f"didim start: output error {cost:.6g} N²·m²", progress)
    converged, reason = False, f"{options.max_iterations} iterations without converging"
    for k in range(1, options.max_iterations + 1):
        began = time.perf_counter()
        candidate = _fit(result, simulated_normal_equations(reg, measured, sim))
        new_phi, new_sim, new_cost, step = _line_search(reg, runs, measured, phi, cost, candidate.phi)
        if new_phi is None:  # no decrease: stationary when even the shortest step leaves the cost flat
            flat = abs(new_cost - cost) <= options.cost_tol * cost
            converged = flat
            reason = ("output error stationary along the Gauss-Newton direction" if flat else
                      "no step along the Gauss-Newton direction decreases the output error")
            _say(f"didim iteration {k}: {reason}", progress)
            break
        change = torque_change(total, new_phi, phi)
        decrease = (cost - new_cost) / max(cost, 1e-300)
        phi, sim, cost, fit = new_phi, new_sim, new_cost, candidate
        history.append({"iteration": k, "cost": cost, "step": step, "torque_change": change,
                        "relative_decrease": decrease})
        _say(f"didim iteration {k}: output error {cost:.6g} N²·m² (step {step:g}, {100 * decrease:.3g} % lower), "
             f"predicted torque changed {100 * change:.3g} % ({time.perf_counter() - began:.1f} s)", progress)
        if change < options.tol or decrease < options.cost_tol:
            converged = True
            reason = ("torque change below tolerance" if change < options.tol
                      else "output error decrease below tolerance")
            break
    return fit, phi, history, converged, reason


def _at(fit: FitResult, phi: np.ndarray, total) -> FitResult:
    """The fit's record at φ (a DIDIM step shortened by the line search is not the QP's answer)."""
    if np.array_equal(phi, fit.phi):
        return fit
    return replace(fit, phi=phi, beta=fit.base.E @ phi, train=metrics_of(total, phi),
                   consistency=tuple(link_consistency(fit.regressor.robot.link_names, phi)))


def refine_fit(result: FitResult, extra: dict, train: Sequence[Path], validate: Sequence[Path], settings,
               options: MethodOptions, progress: bool = True) -> tuple[FitResult, dict]:
    """Refine a least-squares fit with IDIM-IV or DIDIM (module docstring).

    Args:
        result, extra: what :func:`sysid.estimation.identify` returned for ``train``/``validate``.
        train, validate: the expanded training and validation files, in the order fitted.
        settings: the fit's :class:`~sysid.estimation.pipeline.FitSettings` (its source reads the logs).
        options: the method.
        progress: one line per iteration on stderr.

    Returns:
        The refined fit (validation metrics on ``validate``) and ``extra`` with its ``method`` block.

    Raises:
        InputError: a log without a stated controller and no ``--controller-gains``.
    """
    if options.method == "ols":
        return result, {**extra, "method": {"name": "ols"}}
    reg = result.regressor
    began = time.perf_counter()
    runs = _runs(reg, train, extra["inputs"], settings, options, closed_loop=True)
    total = None
    for run in runs:
        ne = measured_normal_equations(reg, run.measured)
        total = ne if total is None else total + ne
    loop = (_iv if options.method == "idim-iv" else _didim)
    fit, phi, history, converged, reason = loop(result, runs, options, total, progress)
    fit = _at(fit, phi, total)
    checks = _runs(reg, validate, extra["validation_inputs"], settings, options, closed_loop=False)
    validation, start_validation = [], []
    for path, run in zip(validate, checks):
        ne = measured_normal_equations(reg, run.measured)
        validation.append((str(path), metrics_of(ne, phi)))
        start_validation.append({"dataset": str(path), "relative_error": metrics_of(ne, result.phi).relative_error})
    data_notes = tuple(w for w in result.warnings if w.startswith("data:"))
    iterations = len(history) - (1 if options.method == "didim" else 0)  # DIDIM's history starts at the OLS point
    note = () if converged else (f"method-not-converged: {options.method} stopped after {iterations} iteration(s): "
                                 f"{reason}; the parameters are its last iterate",)
    fit = replace(fit, validation=tuple(validation), warnings=data_notes + note + fit.warnings)
    info = {"name": options.method, "converged": converged, "reason": reason,
            "iterations": iterations,
            "max_iterations": options.max_iterations, "tolerance": options.tol,
            "tolerance_meaning": "relative RMS change of the predicted torque between iterates",
            **({"cost_tolerance": options.cost_tol} if options.method == "didim" else {}),
            "history": history, "seconds": time.perf_counter() - began,
            "loop": [{"log": run.where, **run.loop.describe(tuple(reg.robot.joints))} for run in runs],
            "start": {"method": "ols", "rmse_total": result.train.rmse_total, "validation": start_validation}}
    return fit, {**extra, "method": info}
