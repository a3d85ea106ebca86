"""``--method idim-iv|didim`` (sysid.pipeline.refine) on closed-loop ever6 recordings.

The score is the model error ``‖Y(φ − φ_true)‖ / ‖Y φ_true‖`` on a held-out motion's regressor
(noise-free states): what a method recovers of the truth, free of the torque noise that the
held-out RMSE adds to every method alike. The noisy runs have a coarse encoder (256 counts per
motor turn: the velocity and acceleration differentiated from it are noisy, the regressor has
errors in its variables, which least squares turns into bias and the closed-loop methods do not)
and 0.05 A current noise.
"""

from __future__ import annotations

import numpy as np
import pytest

from sysid.estimation import FitSettings, identify
from sysid.estimation.instruments import measured_normal_equations
from sysid.pipeline.refine import MethodOptions, _runs, _spec, refine_fit
from tests.pipeline.closed_loop_data import record, truth_of

SETTINGS = FitSettings(cutoff_hz=None, prior=0.0, delay="off")  # fixed choices: no cross-validation to pay for


def _model_error(result, extra, path) -> float:
    run = _runs(result.regressor, [path], [extra["validation_inputs"][0]], SETTINGS, MethodOptions(),
                closed_loop=False)[0]
    a = measured_normal_equations(result.regressor, run.measured).yty_raw.sum(axis=0)
    truth = truth_of(path, result.regressor.names)
    d = result.phi - truth
    return float(np.sqrt(d @ a @ d / (truth @ a @ truth)))


def _fits(robot, train, held, methods):
    ols, extra = identify(robot, [train], [held], SETTINGS)
    out = {"ols": (ols, {**extra, "method": {"name": "ols"}})}
    for method in methods:
        out[method] = refine_fit(ols, extra, [train], [held], SETTINGS, MethodOptions(method), progress=False)
    return out


@pytest.fixture(scope="module")
def noisy(ever6, tmp_path_factory):
    folder = tmp_path_factory.mktemp("methods")
    train = record(ever6, folder / "train.mcap", seconds=6.0, encoder_counts=256, current_noise=0.05)
    held = record(ever6, folder / "held.mcap", seconds=6.0, motion_seed=9)
    return train, held, _fits(ever6, train, held, ("idim-iv", "didim"))


def test_closed_loop_methods_recover_the_truth_better_than_ols_on_noisy_states(noisy):
    train, held, fits = noisy
    errors = {m: _model_error(r, e, held) for m, (r, e) in fits.items()}
    # measured 4.5 % (OLS) against 2.1 % and 2.0 % on 8 s runs: the errors-in-variables bias
    # removed. Asserted: each method at most 0.8x the OLS error, a margin for the 6 s run's
    # smaller sample that still fails if the method did nothing (1.0x) or made it worse
    for method in ("idim-iv", "didim"):
        assert errors[method] <= 0.8 * errors["ols"], errors


def test_every_iterate_is_physically_consistent_and_recorded(noisy):
    _, _, fits = noisy
    for method in ("idim-iv", "didim"):
        result, extra = fits[method]
        assert result.physically_consistent
        info = extra["method"]
        assert info["name"] == method and info["converged"] and info["iterations"] >= 1
        assert info["loop"][0]["source"] == "recorded"


def test_didim_gauss_newton_decreases_the_output_error(noisy):
    _, _, fits = noisy
    costs = [h["cost"] for h in fits["didim"][1]["method"]["history"]]
    assert len(costs) >= 2
    assert all(b < a for a, b in zip(costs, costs[1:]))  # the line search accepts only decreases


def test_a_method_out_of_iterations_says_it_did_not_converge(noisy):
    train, held, fits = noisy
    ols, extra = fits["ols"]
    result, info = refine_fit(ols, extra, [train], [held], SETTINGS,
                              MethodOptions("idim-iv", max_iterations=1, tol=1e-9), progress=False)
    assert info["method"]["converged"] is False and info["method"]["iterations"] == 1
    assert any(w.startswith("method-not-converged:") for w in result.warnings)


def test_a_diverging_replay_stops_the_method_unconverged(noisy, monkeypatch):
    import sysid.pipeline.refine as refine
    from sysid.errors import SolverError

    train, held, fits = noisy
    ols, extra = fits["ols"]

    def diverges(*args, **kwargs):
        raise SolverError("the closed-loop replay diverged at t = 1 s")

    monkeypatch.setattr(refine, "simulate_run", diverges)
    result, info = refine_fit(ols, extra, [train], [held], SETTINGS, MethodOptions("idim-iv"), progress=False)
    assert info["method"]["converged"] is False and "diverged" in info["method"]["reason"]
    np.testing.assert_array_equal(result.phi, ols.phi)  # nothing better was found: the start is kept


@pytest.mark.slow
def test_closed_loop_methods_match_ols_on_noise_free_data(ever6, tmp_path):
    train = record(ever6, tmp_path / "train.mcap")
    held = record(ever6, tmp_path / "held.mcap", motion_seed=9)
    fits = _fits(ever6, train, held, ("idim-iv", "didim"))
    errors = {m: _model_error(r, e, held) for m, (r, e) in fits.items()}
    # noise-free: OLS is limited by the filter and the differentiation only (0.30 % measured),
    # which the other methods share; 1.1x allows their fixed points to sit a little apart
    for method in ("idim-iv", "didim"):
        assert errors[method] <= 1.1 * errors["ols"] + 1e-4, errors


@pytest.mark.parametrize("kwargs, fragment", [({"method": "gn"}, "--method"),
                                              ({"max_iterations": 0}, "--method-iterations"),
                                              ({"method": "idim-iv", "tol": 0.0}, "--method-tolerance"),
                                              ({"controller_gains": "400,20"}, "--controller-gains")])
def test_bad_method_options_say_what_to_give(kwargs, fragment):
    from sysid.errors import InputError

    with pytest.raises(InputError, match=fragment):
        MethodOptions(**kwargs)


def test_the_methods_process_the_data_with_the_fits_delay():
    """The closed-loop methods read the fit's preprocessing back, its delay of the torque included (a
    params.json from before the delay existed: none)."""
    pre = {"cutoff_hz": 20.0, "order": 4, "decimate": 1, "velocity": "differentiate", "trim_s": None,
           "torque": "parallel"}
    assert _spec({"preprocessing": {**pre, "delay_s": 0.002}}).delay_s == 0.002
    assert _spec({"preprocessing": pre}).delay_s == 0.0
