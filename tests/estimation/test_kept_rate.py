"""Scoring passes filtered at the kept rate: the fit's kept samples and raw columns, the parallel
filter still consistent, and the same cut-off and prior choice as the log-rate scoring."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from sysid.dataset import write_dataset
from sysid.errors import InputError
from sysid.estimation import FitOptions, FitSettings, identify, kept_rate
from sysid.estimation.accumulate import kept_arrays
from sysid.regressor import Regressor
from sysid.signals.filtering import Preprocessing
from sysid.signals.windows import Window, process_window

from tests.helpers import synthetic_dataset

DT = 1e-3


@pytest.fixture(scope="module")
def window(ever6):
    """6 s of noise-free 1 kHz ever6 motion whose torque is exactly Y·φ (+ the known armature)."""
    reg = Regressor(ever6)
    phi = reg.nominal()
    ds = synthetic_dataset(ever6, phi, seconds=6.0, dt=DT, noise=0.0, seed=5)
    return reg, phi, ds


def test_the_step_is_the_decimation_for_low_cut_offs_only():
    assert kept_rate.scoring_step(Preprocessing(2.0, decimate=5), DT) == 5
    assert kept_rate.scoring_step(Preprocessing(12.0, decimate=5), DT) == 5  # 12 Hz <= 200 Hz / 16
    assert kept_rate.scoring_step(Preprocessing(20.0, decimate=5), DT) == 1
    assert kept_rate.scoring_step(Preprocessing(5.0, decimate=1), 0.01) == 1  # nothing to gain at 100 Hz
    assert kept_rate.scoring_step(Preprocessing(5.0, decimate=5, torque="direct"), DT) == 1


@pytest.mark.parametrize("cutoff", [3.0, 12.0])
def test_kept_samples_and_raw_columns_are_the_fits_and_the_filter_stays_parallel(window, cutoff):
    reg, phi, ds = window
    spec = Preprocessing(cutoff, decimate=5)
    trim = spec.trim_samples(DT)
    n = ds.n_samples
    w = Window(0, n, trim, n - trim)
    # a torque that is exactly Y·φ + known at the states the pass computes (the positions filtered
    # and differentiated): then parallel filtering makes filt(τ) = filt(Y)·φ + filt(known) exactly
    s = process_window(ds.t, ds.q, ds.dq, ds.tau, replace(spec, torque="none"), DT, w, trim)
    tau = reg.torque(s.q, s.dq, s.ddq, phi)
    args = (reg, ds.t, ds.q, ds.dq, tau, spec, DT, w, trim)
    z_fit, known_fit, tau_fit, z_raw, known_raw, tau_raw, keep = kept_arrays(*args)
    z_c, known_c, tau_c, z_raw_c, known_raw_c, tau_raw_c, keep_c = kept_arrays(*args, step=5)
    np.testing.assert_array_equal(keep_c, keep)  # the same kept samples
    np.testing.assert_array_equal(tau_raw_c, tau_raw)  # and raw target
    # the raw columns are the fit's states' (one regressor evaluation per sample: the same numbers)
    np.testing.assert_allclose(z_raw_c, z_raw, rtol=0, atol=1e-12 * np.abs(z_raw).max())
    np.testing.assert_allclose(known_raw_c, known_raw, rtol=0, atol=1e-12 * np.abs(known_raw).max())
    scale = np.sqrt(np.mean(tau_fit ** 2))

    def inconsistency(z, known, target):
        return np.sqrt(np.mean((reg.expand(z) @ phi + known - target) ** 2)) / scale

    # the log-rate pass holds the identity to rounding (the same filter on both sides); the
    # kept-rate pass to the anti-aliasing filter's departure from 1 on the rigid-body part (below
    # 1e-5 in power over the band the cut-off passes; measured 5e-9 at 3 Hz, 3e-8 at 12 Hz)
    assert inconsistency(z_fit, known_fit, tau_fit) < 1e-9
    assert inconsistency(z_c, known_c, tau_c) < 1e-6
    # and both filters agree where the motion is: the kept-rate filtered torque within 3e-4 of the
    # log-rate one (they differ near the cut-off only, the Butterworth designed for 200 Hz, not
    # 1 kHz: measured 1.6e-5 at 3 Hz, 9e-5 at 12 Hz)
    assert np.sqrt(np.mean((tau_c - tau_fit) ** 2)) < 3e-4 * scale


def test_a_step_that_does_not_divide_the_decimation_is_refused(window):
    reg, _, ds = window
    spec = Preprocessing(3.0, decimate=5)
    with pytest.raises(InputError, match="divide the decimation"):
        kept_rate.kept_arrays_at(reg, ds.t, ds.q, ds.dq, ds.tau, spec, DT, Window(0, 6000, 1000, 5000), 1000, 2)


def test_the_choice_and_its_scores_are_the_log_rate_scorings(ever6, tmp_path, monkeypatch):
    """A 10 s, 1 kHz noisy log, scored on segments: the kept-rate scoring of the low cut-offs moves
    no score by more than a tenth of the tie tolerance, and the choice is the same."""
    from sysid.estimation import cv_subset, passes
    from sysid.estimation.select import TIE_TOLERANCE

    path = tmp_path / "log.mcap"
    write_dataset(synthetic_dataset(ever6, Regressor(ever6).nominal(), seconds=10.0, dt=DT, noise=0.05, seed=8), path)
    settings = FitSettings(options=FitOptions(consistency="none"))
    monkeypatch.setattr(cv_subset, "SCORE_SAMPLES", 4000)
    _, kept = identify(ever6, [path], [], settings)
    monkeypatch.setattr(cv_subset, "scoring_step", lambda spec, dt: 1)
    monkeypatch.setattr(passes, "scoring_step", lambda spec, dt: 1)
    _, logged = identify(ever6, [path], [], settings)
    a, b = kept["selection"], logged["selection"]
    assert a["segments"] == b["segments"] and all(s is not None for s in a["segments"])
    assert (a["cutoff_hz"], a["prior"]) == (b["cutoff_hz"], b["prior"])
    moved = {k: abs(a["scores_rmse_Nm"][k] / v - 1.0) for k, v in b["scores_rmse_Nm"].items()}
    assert max(moved.values()) < 0.1 * TIE_TOLERANCE, max(moved.items(), key=lambda kv: kv[1])
    assert any(v > 0 for v in moved.values())  # the kept-rate scoring did run (else this test shows nothing)
