"""Untidy logs: gaps, exact repeats, backwards time, non-finite values; resampling accuracy."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from sysid.acquisition.import_common import ImportOptions
from sysid.acquisition.import_csv import CsvOptions, import_csv
from sysid.acquisition.resample import CleanOptions, Stream, resample_streams
from sysid.errors import DatasetError, InputError
from tests.acquisition.import_helpers import write_csv

T_START = 12.5  # [s] the logs do not start at 0; the dataset does
AMP, F_Q, F_I = 0.8, 0.5, 0.7  # position amplitude [rad], position / current frequencies [Hz]


def signals(t: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """q [rad], dq [rad/s], current [A] of n joints at absolute times t [s]."""
    phase = np.arange(n) * 0.4
    w = 2 * np.pi * F_Q
    q = AMP * np.sin(w * t[:, None] + phase)
    dq = AMP * w * np.cos(w * t[:, None] + phase)
    current = 0.5 * np.sin(2 * np.pi * F_I * t[:, None] + phase) + 0.1 * np.arange(n)
    return q, dq, current


def log_csv(path: Path, t: np.ndarray, names: tuple[str, ...], velocity: bool = True) -> Path:
    q, dq, current = signals(t, len(names))
    header = ["t"] + [f"{j}.q" for j in names] + ([f"{j}.dq" for j in names] if velocity else []) + \
        [f"{j}.i" for j in names]
    return write_csv(path, header, np.column_stack([t, q] + ([dq] if velocity else []) + [current]))


def test_100hz_log_with_2_to_12_ms_gaps_lands_on_a_uniform_grid(tmp_path: Path, ever6) -> None:
    rng = np.random.default_rng(4)
    n_steps = 600
    extra = np.where(rng.random(n_steps) < 0.15, rng.uniform(0.002, 0.012, n_steps), 0.0)  # 2-12 ms gaps
    jitter = rng.uniform(-2e-4, 2e-4, n_steps)  # +-0.2 ms stamp jitter on the nominal 10 ms step
    t = T_START + np.concatenate([[0.0], np.cumsum(0.01 + extra + jitter)])
    res = import_csv(log_csv(tmp_path / "arm100.csv", t, ever6.joints), ever6)
    ds, cleaning = res.dataset, res.dataset.metadata["import"]["cleaning"]
    steps = np.diff(t)
    dt = cleaning["sample_time_s"]
    # Irregular steps, median 10.02 ms: within 2 % of 100 Hz, so the grid takes the round rate
    # (every log of this robot at 100 Hz lands on the same grid).
    assert abs(np.median(steps) - 0.01) > 1e-5 and dt == 0.01
    assert cleaning["rate_from"].startswith("median step") and "rounded to 100 Hz" in cleaning["rate_from"]
    np.testing.assert_array_equal(np.diff(np.round(ds.t * 1e9)), round(dt * 1e9))  # uniform to the ns
    assert cleaning["gaps"] == int((steps > 1.5 * dt).sum()) > 0
    assert cleaning["largest_step_s"] == pytest.approx(steps.max(), abs=2e-9)  # ns rounding of both ends
    assert cleaning["repeats_dropped"] == 0 and cleaning["resampled"]
    assert 0.5 < cleaning["resampled_fraction"] <= 1.0  # after the first gap the grid leaves the samples
    assert ds.n_samples == cleaning["samples_out"] == math.floor((t[-1] - t[0]) / dt + 1e-6) + 1
    q, dq, current = signals(ds.t + T_START, ds.n_joints)
    # Not-a-knot cubic spline: error ~ (5/384) h^4 max|q''''| = 0.013 * (22.5 ms)^4 * 0.8 (pi)^4
    # = 2.6e-7 rad at the longest step; 1e-6 rad leaves room for the non-uniform knots and the ends.
    np.testing.assert_allclose(ds.q, q, rtol=0, atol=1e-6)
    # Linear interpolation: error <= h^2/8 max|f''| = 6.3e-5 s^2 * 0.8 pi^3 = 1.6e-3 rad/s for dq
    # and 6.3e-5 s^2 * 0.5 (1.4 pi)^2 = 6.1e-4 A for the current (h = 22.5 ms).
    np.testing.assert_allclose(ds.dq, dq, rtol=0, atol=1.6e-3)
    np.testing.assert_allclose(ds.current, current, rtol=0, atol=6.1e-4)
    assert np.array_equal(ds.tau, ds.current * ever6.torque_per_amp())  # eq. 6 exactly, after resampling
    assert "resampled" in res.summary and "largest step" in res.summary


def test_1khz_log_with_5_5_percent_exact_repeats(tmp_path: Path, ever6) -> None:
    rng = np.random.default_rng(5)
    n_unique, n_repeat = 3780, 220  # 220 of 4000 rows = 5.5 %
    t = T_START + np.arange(n_unique) / 1000.0
    q, dq, current = signals(t, ever6.dof)
    rows = np.column_stack([t, q, dq, current])
    after = np.sort(rng.choice(n_unique, n_repeat, replace=False))
    logged = np.insert(rows, after + 1, rows[after], axis=0)  # each repeat follows its original
    header = ["t"] + [f"{j}.{k}" for k in ("q", "dq", "i") for j in ever6.joints]
    res = import_csv(write_csv(tmp_path / "arm1k.csv", header, logged), ever6)
    ds, cleaning = res.dataset, res.dataset.metadata["import"]["cleaning"]
    assert cleaning["rows_read"] == 4000 and cleaning["repeats_dropped"] == n_repeat
    assert cleaning["streams"][0]["repeats_fraction"] == pytest.approx(0.055, abs=1e-12)
    assert cleaning["rate_hz"] == pytest.approx(1000.0, abs=1e-9) and not cleaning["resampled"]
    # Once the repeats are gone the log is uniform: the samples come through unchanged.
    assert ds.n_samples == n_unique
    np.testing.assert_array_equal(ds.q, q)
    np.testing.assert_array_equal(ds.dq, dq)
    np.testing.assert_array_equal(ds.current, current)
    assert "dropped 220 exact repeats (5.5 %)" in res.summary


def test_held_samples_with_new_times_are_kept(tmp_path: Path, ever6) -> None:
    t = np.arange(200) * 0.01
    q, dq, current = signals(t, ever6.dof)
    q[50:120], dq[50:120], current[50:120] = q[50], 0.0, current[50]  # the arm rests 0.7 s
    header = ["t"] + [f"{j}.{k}" for k in ("q", "dq", "i") for j in ever6.joints]
    ds = import_csv(write_csv(tmp_path / "rest.csv", header, np.column_stack([t, q, dq, current])), ever6).dataset
    assert ds.metadata["import"]["cleaning"]["streams"][0]["stale_rows_kept"] == 69
    np.testing.assert_array_equal(ds.q, q)  # nothing interpolated across the rest


def test_velocity_is_derived_when_absent(tmp_path: Path, ever6) -> None:
    t = T_START + np.arange(400) * 0.01
    res = import_csv(log_csv(tmp_path / "noqd.csv", t, ever6.joints, velocity=False), ever6)
    _, dq, _ = signals(res.dataset.t + T_START, ever6.dof)
    # Derivative of the cubic spline at its knots: O(h^3) at worst, h^3/24 max|q''''| = 3e-6 rad/s
    # (h = 10 ms); measured ~2e-8 inside (superconvergence at the knots) and 1.4e-5 rad/s at the
    # not-a-knot ends, so 5e-5 rad/s bounds both with a margin of 3.
    np.testing.assert_allclose(res.dataset.dq, dq, rtol=0, atol=5e-5)
    assert res.dataset.metadata["import"]["velocity"] == "derived from positions"
    assert any("no velocity" in note for note in res.notes)


def test_rate_flag_sets_the_grid(tmp_path: Path, ever6) -> None:
    t = T_START + np.arange(300) * 0.01
    opts = ImportOptions(clean=CleanOptions(rate_hz=200.0))
    ds = import_csv(log_csv(tmp_path / "up.csv", t, ever6.joints), ever6, options=opts).dataset
    assert ds.metadata["rate_hz"] == 200.0 and ds.n_samples == 599
    assert ds.metadata["import"]["cleaning"]["rate_from"] == "--rate"
    np.testing.assert_array_equal(ds.q[::2], signals(t, ever6.dof)[0])  # every other point is a sample


def _stream(t_ns: np.ndarray, q: np.ndarray) -> Stream:
    return Stream("log.csv", "line", t_ns, np.arange(2, len(t_ns) + 2), ("j1",), {"q": q, "current": q})


def test_time_going_backwards_names_the_line() -> None:
    t = np.arange(10) * 10_000_000
    t[6] = t[4]
    with pytest.raises(DatasetError, match=r"^log\.csv: time goes backwards at line 8 .*line 7"):
        resample_streams([_stream(t, np.arange(10.0)[:, None])])


def test_same_time_other_values_is_an_error() -> None:
    t = np.arange(10) * 10_000_000
    t[3] = t[2]
    with pytest.raises(DatasetError, match=r"does not advance .* line 5"):
        resample_streams([_stream(t, np.arange(10.0)[:, None])])


def test_a_gap_over_max_gap_is_an_error_naming_the_line() -> None:
    t = np.arange(20) * 10_000_000
    t[12:] += 500_000_000
    q = 0.1 * np.arange(20.0)[:, None]
    with pytest.raises(DatasetError, match=r"0\.51 s gap before line 14 exceeds --max-gap 0\.1 s"):
        resample_streams([_stream(t, q)])
    assert resample_streams([_stream(t, q)], CleanOptions(max_gap_s=1.0)).report["gaps"] == 1


def test_nonfinite_values_fail_or_are_dropped() -> None:
    t = np.arange(20) * 10_000_000
    q = 0.1 * np.arange(20.0)[:, None]
    q[7, 0] = np.nan
    with pytest.raises(DatasetError, match=r"^log\.csv line 9: q of j1 is nan; .*--drop-nonfinite"):
        resample_streams([_stream(t, q)])
    out = resample_streams([_stream(t, q)], CleanOptions(drop_nonfinite=True))
    assert out.report["nonfinite_dropped"] == 1 and out.report["resampled_samples"] == 1
    np.testing.assert_allclose(out.channels["q"][7], 0.7, atol=1e-12)  # a straight line, rounding only


def test_bad_options() -> None:
    with pytest.raises(InputError, match="--rate"):
        CleanOptions(rate_hz=0.0)
    with pytest.raises(InputError, match="--max-gap"):
        CleanOptions(max_gap_s=-1.0)
    with pytest.raises(InputError, match="template"):
        CsvOptions(position="q_of_joint")
