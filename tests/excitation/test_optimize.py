"""The optimised preset (sysid.excitation.optimize): better conditioned than the paper's, safe, on time."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from sysid.errors import InputError
from sysid.excitation import OptimizationOptions, design_excitation, excitation_quality, spectral_objective
from sysid.model import load_robot
from sysid.regressor import Regressor, base_parameters


def _spd(r: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    w = rng.standard_normal((4 * r, r)) * rng.uniform(0.2, 3.0, r)
    a = w.T @ w
    d = 1 / np.sqrt(np.diag(a))
    return a * np.outer(d, d)


@pytest.mark.parametrize("sharpness", [4.0, 12.0, math.inf])
def test_spectral_objective_value_and_gradient(sharpness):
    a = _spd(8, seed=2)
    value, grad = spectral_objective(a, sharpness)
    lam = np.linalg.eigvalsh(a)
    log_kappa = 0.5 * math.log(lam[-1] / lam[0])  # log κ(W_n) = ½ log cond(A_n)
    # the surrogate is an upper bound of log κ, tight to (log r)/p (exact for p = inf)
    assert log_kappa - 1e-12 <= value <= log_kappa + math.log(8) / sharpness + 1e-12
    rng = np.random.default_rng(0)
    for _ in range(3):
        e = rng.standard_normal(a.shape)
        e = 0.5 * (e + e.T)
        h = 1e-6
        fd = (spectral_objective(a + h * e, sharpness)[0] - spectral_objective(a - h * e, sharpness)[0]) / (2 * h)
        # central difference, eigenvalues well separated: truncation ~h², round-off ~1e-16/h
        assert np.sum(grad * e) == pytest.approx(fd, rel=1e-6, abs=1e-8)


def _compare_with_paper(time_limit: float, max_iter: int | None = None) -> tuple[float, float, object]:
    robot = load_robot("ever6")
    paper = design_excitation(robot, "paper")
    optimized = design_excitation(robot, "optimized", time_limit_s=time_limit, max_iter=max_iter)
    # the same function computes both figures, on trajectories of the same duration and limits
    assert optimized.timing.duration == paper.timing.duration
    reg = Regressor(robot)
    base = base_parameters(reg)
    assert excitation_quality(reg, base, paper.trajectory).condition_number == paper.quality.condition_number
    assert excitation_quality(reg, base, optimized.trajectory).condition_number == pytest.approx(
        optimized.quality.condition_number, rel=1e-12)  # same samples, same function: round-off only
    report = optimized.optimization
    print(f"\never6, {paper.timing.duration:.2f} s: paper condition number {paper.quality.condition_number:.4g} "
          f"(log det {paper.quality.log_det:.4g}); optimized {optimized.quality.condition_number:.4g} "
          f"(log det {optimized.quality.log_det:.4g}) in {report.total_s:.1f} s, {report.iterations} iterations, "
          f"{report.status}, time limit {time_limit:g} s")
    assert optimized.limits.ok and optimized.started_from == "paper"
    assert report.initial.condition_number == pytest.approx(paper.quality.condition_number, rel=1e-12)
    return paper.quality.condition_number, optimized.quality.condition_number, optimized


def test_optimized_beats_the_paper_preset_quickly():
    """8 iterations per start and stage show the result in the default run (the slow test uses the
    defaults). The stopping rule is the iteration count, not the clock (issue 14), so the result is
    the same on a loaded machine; the time limit is a safety cut far above what 8 iterations take."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a cut by the clock warns: it must not happen here
        paper, optimized, result = _compare_with_paper(time_limit=600.0, max_iter=8)
    assert optimized < paper
    assert optimized < 0.02 * paper  # 2 starts x (8 + 8 polish) measured 4.08 against 532.5; 2.4x leaves room
    assert result.quality.log_det > design_excitation(load_robot("ever6"), "paper").quality.log_det  # D-opt too
    report = result.optimization
    assert report.iterations <= report.starts * (8 + 8) and not report.hit_time_limit


@pytest.mark.slow
def test_optimized_beats_the_paper_preset_with_the_default_budget():
    paper, optimized, result = _compare_with_paper(time_limit=60.0)
    assert optimized < 4.0  # issue 16: kappa <= 4 (measured 3.51 with the defaults)
    assert result.optimization.total_s <= 60.0 + 2.0


def test_optimized_works_without_a_paper_preset():
    robot = load_robot("vsa_torso", joints=["r_joint1", "r_joint2", "r_joint3"])
    # the clearance constraint is covered by tests/collision/test_constraint.py; here it would cost
    # ~100x the rest of the design (distances and gradients per pair and sample)
    result = design_excitation(robot, "optimized", periods=2, time_limit_s=600.0, max_iter=10, seed=3,
                               clearance=None)
    assert result.started_from == "random" and result.limits.ok
    report = result.optimization
    print(f"\nvsa_torso right arm 3 joints: random start {report.initial.condition_number:.4g} -> "
          f"{report.final.condition_number:.4g} in {report.total_s:.1f} s ({report.status})")
    assert report.final.condition_number < report.initial.condition_number
    assert result.quality.condition_number == report.final.condition_number


def test_casadi_and_matplotlib_are_imported_lazily():
    code = ("import sys, sysid.excitation, sysid.regressor.symbolic; "
            "assert 'casadi' not in sys.modules and 'matplotlib' not in sys.modules, sorted(sys.modules)")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr[-500:]


def test_option_validation():
    with pytest.raises(InputError, match="time limit"):
        OptimizationOptions(time_limit_s=0.0)
    with pytest.raises(InputError, match="margin"):
        OptimizationOptions(margin=0.7)
    with pytest.raises(InputError, match="time limit"):
        design_excitation(load_robot("ever6"), "optimized", time_limit_s=-1.0)


def test_default_iterations_shrink_with_the_number_of_joints():
    """60 per start and stage up to 6 joints (the pinned designs), fewer beyond so a 12-joint
    design ends on its iteration limit well inside the 60 s cap, never below 15."""
    from sysid.excitation.optimize import default_max_iter

    assert [default_max_iter(n) for n in (1, 6, 7, 12, 24, 100)] == [60, 60, 51, 30, 15, 15]


def _handlers(_: int) -> tuple[object, object]:
    import signal

    return signal.getsignal(signal.SIGTERM), signal.getsignal(signal.SIGINT)


def test_start_workers_die_silently_on_the_pools_sigterm():
    """The pool's shutdown SIGTERMs its workers; with the CLI's handler inherited they printed a traceback."""
    import multiprocessing as mp
    import signal

    from sysid.excitation.optimize import _worker_signals

    previous = signal.signal(signal.SIGTERM, lambda *_: None)  # a handler the fork would inherit, like the CLI's
    try:
        with mp.get_context("fork").Pool(1, initializer=_worker_signals) as pool:
            assert pool.map(_handlers, [0]) == [(signal.SIG_DFL, signal.SIG_IGN)]
    finally:
        signal.signal(signal.SIGTERM, previous)
