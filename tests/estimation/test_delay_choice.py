"""The torque channel's delay: the 1-D search, its parsing, and ``--delay auto`` on a delayed synthetic log."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sysid.dataset import Dataset, write_dataset
from sysid.errors import InputError
from sysid.estimation import FitOptions, FitSettings, identify
from sysid.estimation.delay_choice import keep_delay, parabola_at, parse_delay, predicted_gain, search_delay, vertex
from sysid.regressor import Regressor

from tests.helpers import consistent_truth

NOISE = 0.05  # N·m, white torque noise of the synthetic logs
DELAY = 0.003  # s, the synthetic torque's delay behind the kinematics (0.3 of a 100 Hz sample)


def _rmse_of(delay_true: float, floor: float = 0.085, slope: float = 12.0):
    """A cross-validated RMSE's shape in the delay: sqrt(floor² + (slope·(d − d_true))²)."""
    calls = []

    def score(delays: list[float]) -> list[float]:
        calls.extend(delays)
        return [math.sqrt(floor**2 + (slope * (d - delay_true)) ** 2) for d in delays]

    return score, calls


@pytest.mark.parametrize("delay_true", [0.00204, -0.0031, 0.0, 0.0147])
def test_search_finds_the_minimum_of_a_quadratic_mean_square(delay_true):
    """The mean square is a parabola in d here, so the refinement lands on it (to 1e-9 s) within the budget;
    a minimum beyond the first bracket (14.7 ms with a 10 ms step) is reached by stepping outward."""
    score, calls = _rmse_of(delay_true)
    tried = search_delay(score, 0.01)
    best = min(tried, key=tried.get)
    assert abs(best - delay_true) < 1e-9
    assert len(calls) <= 7 and list(tried)[0] == 0.0


def test_search_stays_within_its_limit_and_handles_failures():
    score, _ = _rmse_of(0.05)  # beyond the 20 ms limit: the limit's end is the best tried
    tried = search_delay(score, 0.01, limit=0.02)
    assert max(tried) == pytest.approx(0.02) and min(tried, key=tried.get) == pytest.approx(0.02)
    failed = search_delay(lambda ds: [None if d != 0.0 else 1.0 for d in ds], 0.01)  # every other fit failed
    assert min(failed, key=lambda d: math.inf if failed[d] is None else failed[d]) == 0.0
    score, calls = _rmse_of(0.002)
    reused = search_delay(score, 0.01, known={0.0: score([0.0])[0]})  # a score of 0 given: not computed again
    assert calls.count(0.0) == 1 and list(reused)[0] == 0.0 and calls[1:3] == [-0.01, 0.01]


def test_search_stops_after_the_bracket_when_the_parabola_promises_nothing():
    """No delay (0.04 ms, a 1e-5 gain): three scores, then stop; a 2 ms delay (a 2.4 % gain): the search goes on."""
    score, calls = _rmse_of(0.00004)
    tried = search_delay(score, 0.01, min_gain=1e-3)
    assert len(calls) == 3 and sorted(tried) == [-0.01, 0.0, 0.01]
    score, calls = _rmse_of(0.002)
    tried = search_delay(score, 0.01, min_gain=1e-3)
    assert len(calls) > 3 and abs(min(tried, key=tried.get) - 0.002) < 1e-9
    points = [(-0.01, score([-0.01])[0]), (0.0, score([0.0])[0]), (0.01, score([0.01])[0])]
    # the mean square is exactly a parabola here: its minimum is the floor, 0.085 N·m
    assert predicted_gain(points) == pytest.approx(1.0 - 0.085 / points[1][1], rel=1e-9)
    assert parabola_at([(0.0, 1.0), (1.0, 0.0), (2.0, 1.0)], 3.0) == pytest.approx(4.0)
    assert predicted_gain([(-1.0, 1.0), (0.0, 2.0), (1.0, 1.0)]) is None  # a maximum


def test_vertex():
    assert vertex([(-1.0, 4.0), (0.0, 1.0), (2.0, 1.0)]) == pytest.approx(1.0)  # (x - 1)^2 scaled: through them
    assert vertex([(-1.0, 1.0), (0.0, 2.0), (1.0, 1.0)]) is None  # a maximum
    assert vertex([(0.0, 0.0), (1.0, 1.0), (2.0, 2.0)]) is None  # a line
    with pytest.raises(InputError):
        vertex([(1.0, 0.0), (0.0, 0.0), (2.0, 0.0)])


def test_keep_delay_asks_every_fold():
    """Kept: 2.5 % better pooled and on every fold (ever6's 2 ms lag, 4 folds). Not kept: 0.8 % better pooled
    from one fold, the other two worse (as the Kinova current logs at -10 ms), or within the tie tolerance."""
    n = 1000
    without = [(0.0876**2 * n, n), (0.0878**2 * n, n), (0.0874**2 * n, n), (0.0889**2 * n, n)]
    lagged = [(0.0856**2 * n, n), (0.0852**2 * n, n), (0.0848**2 * n, n), (0.0868**2 * n, n)]
    keep, why = keep_delay(without, lagged)
    assert keep and "each of the 4" in why
    one_fold = [(3.277**2 * n, n), (3.544**2 * n, n), (1.914**2 * n, n)]
    skewed = [(3.280**2 * n, n), (3.546**2 * n, n), (1.854**2 * n, n)]  # pooled 1 % better, 1 fold of 3
    keep, why = keep_delay(one_fold, skewed)
    assert not keep and "1 of 3" in why
    tie = [(s * (1 - 1e-3), k) for s, k in without]  # every fold 0.05 % better in RMSE: within 0.2 %
    keep, why = keep_delay(without, tie)
    assert not keep and "tie tolerance" in why
    with pytest.raises(InputError, match="same folds"):
        keep_delay(without, lagged[:3])


def test_parse_delay():
    assert parse_delay("auto") == "auto" and parse_delay("OFF") == "off" and parse_delay("0.002") == 0.002
    for bad in ("soon", "nan", "0.5", "-1"):
        with pytest.raises(InputError, match="--delay"):
            parse_delay(bad)
    with pytest.raises(InputError, match="--delay"):
        FitSettings(delay="later")


def _motion(robot, t: np.ndarray, seed: int):
    """tests.helpers.smooth_motion's multi-sine, evaluated at the times t [s]."""
    rng = np.random.default_rng(seed)
    lim = robot.limit_arrays()
    lo = np.where(np.isfinite(lim["lower"]), lim["lower"], -1.0)
    hi = np.where(np.isfinite(lim["upper"]), lim["upper"], 1.0)
    mid, amp = (lo + hi) / 2, (hi - lo) * 0.3
    q, dq, ddq = (np.zeros((t.size, robot.dof)) for _ in range(3))
    for f in (0.2, 0.45, 0.7, 1.3):
        w = 2 * np.pi * f
        phase = rng.uniform(0, 2 * np.pi, robot.dof)
        q += amp / 4 * np.sin(w * t[:, None] + phase)
        dq += amp / 4 * w * np.cos(w * t[:, None] + phase)
        ddq -= amp / 4 * w * w * np.sin(w * t[:, None] + phase)
    return q + mid, dq, ddq


def _log(robot, folder, delay: float):
    """A 30 s, 100 Hz ever6 log whose torque is that of the state ``delay`` earlier, plus white noise."""
    reg = Regressor(robot)
    truth = consistent_truth(reg, seed=21)
    t = np.arange(0.0, 30.0, 0.01)
    q, dq, _ = _motion(robot, t, seed=22)
    tau = reg.torque(*_motion(robot, t - delay, seed=22), truth)
    tau = tau + NOISE * np.random.default_rng(23).standard_normal(tau.shape)
    path = folder / f"delayed_{1e3 * delay:g}ms.mcap"
    write_dataset(Dataset(t=t, q=q, dq=dq, current=tau / robot.torque_per_amp(), tau=tau, names=robot.joints,
                          metadata={"robot": robot.name}), path)
    return path


@pytest.fixture(scope="module")
def delayed_log(ever6, tmp_path_factory):
    return _log(ever6, tmp_path_factory.mktemp("delay"), DELAY)


def test_auto_delay_keeps_none_without_a_delay(ever6, tmp_path):
    """The same log without a delay: the search's best point (a few microseconds) does not beat none."""
    settings = FitSettings(options=FitOptions(consistency="none"), cutoff_hz=20.0, prior=0.0)
    assert settings.delay == "auto"  # the default
    _, extra = identify(ever6, [_log(ever6, tmp_path, 0.0)], [], settings)
    record = extra["delay"]
    assert record["how"] == "auto" and record["delay_s"] == 0.0 and extra["preprocessing"]["delay_s"] == 0.0, record
    assert abs(record["best_delay_s"]) < 2e-4 and "none used" in record["reason"]
    assert all(len(v) == record["folds"] >= 2 for v in record["fold_rmse_Nm"].values()) and record["fold_rmse_Nm"]


def test_auto_delay_is_found_and_kept(ever6, delayed_log):
    """--delay auto on a log delayed by 3 ms: found to 0.2 ms (the bracket is ±10 ms, the CV score's noise
    moves its minimum by ~0.05 ms here), kept, recorded with both scores; the fit reaches the noise."""
    settings = FitSettings(options=FitOptions(consistency="none"), cutoff_hz=20.0, prior=0.0, delay="auto")
    result, extra = identify(ever6, [delayed_log], [], settings)
    record = extra["delay"]
    assert record["how"] == "auto" and abs(record["delay_s"] - DELAY) < 2e-4, record
    assert record["score_with_rmse_Nm"] < record["score_without_rmse_Nm"] * (1 - record["tie_tolerance"])
    assert extra["preprocessing"]["delay_s"] == record["delay_s"] and extra["selection"]["delay"] == record
    assert extra["selection"]["reason"] == "cut-off and prior given"  # only the delay was chosen
    # train RMSE² = noise² + what 46 parameters fit of it; 3 % above the noise leaves model error below 0.25·noise
    assert result.train.rmse_total < 1.03 * NOISE
    given, extra_given = identify(ever6, [delayed_log], [], FitSettings(
        options=FitOptions(consistency="none"), cutoff_hz=20.0, prior=0.0, delay=DELAY))
    assert extra_given["delay"]["how"] == "given" and extra_given["preprocessing"]["delay_s"] == DELAY
    off, _ = identify(ever6, [delayed_log], [], FitSettings(options=FitOptions(consistency="none"), cutoff_hz=20.0,
                                                            prior=0.0, delay="off"))
    # the 3 ms delay costs the undelayed fit: its RMSE is well above the noise
    assert off.train.rmse_total > 1.1 * given.train.rmse_total


def test_the_refinement_stops_when_the_parabola_misleads_and_none_is_best():
    """A score sharper than a parabola at 0 (|d|-like): the bracket's parabola puts its minimum off
    0, that point scores worse than none, and the search stops there (one refinement, not a walk
    of refinements closing in on 0)."""
    from sysid.estimation.delay_choice import search_delay

    calls = []

    def score(delays):
        calls.append(list(delays))
        return [1.0 + 40.0 * abs(d) + (3e3 * d if d > 0 else 0.0) for d in delays]

    tried = search_delay(score, 0.01)
    assert min(tried, key=tried.get) == 0.0
    assert len(calls) == 2 and len(calls[1]) == 1  # the bracket, then one refinement
