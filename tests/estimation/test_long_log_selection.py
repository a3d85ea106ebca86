"""Choosing the cut-off and prior on a long log: a bounded subset spread over the whole log, one
decode of the file, and a fit that is the explicit fit of the chosen options.

The scoring budget is shrunk for the tests (a 20 s, 100 Hz log of 2000 samples is "long" with a
budget of 800 kept samples), so the path a 1 h, 1 kHz log takes runs in about a second.
"""

from __future__ import annotations

import numpy as np
import pytest

from sysid.dataset import write_dataset
from sysid.errors import InputError
from sysid.estimation import FitOptions, FitSettings, cv_subset, identify, passes
from sysid.regressor import Regressor

from tests.helpers import synthetic_dataset

FAST = FitOptions(consistency="none")


@pytest.fixture(scope="module")
def long_log(ever6, tmp_path_factory):
    path = tmp_path_factory.mktemp("long") / "long.mcap"
    write_dataset(synthetic_dataset(ever6, Regressor(ever6).nominal(), seconds=20.0, seed=3), path)
    return path


@pytest.fixture(scope="module")
def whole_choice(ever6, long_log):
    """The defaults with a budget that holds the whole log: every candidate scored on all of it."""
    assert cv_subset.SCORE_SAMPLES >= 2000  # the 20 s, 100 Hz log is within the default budget
    return identify(ever6, [long_log], [], FitSettings(options=FAST))


def test_candidates_score_segments_spread_over_the_whole_log_and_the_file_is_decoded_once(
        ever6, long_log, whole_choice, monkeypatch):
    decoded = []
    real = passes.Passes.read

    def counted(self, path):
        decoded.append(path)
        return real(self, path)

    monkeypatch.setattr(passes.Passes, "read", counted)
    monkeypatch.setattr(cv_subset, "SCORE_SAMPLES", 800)
    result, extra = identify(ever6, [long_log], [], FitSettings(options=FAST))
    assert decoded == [long_log]  # every candidate's pass and the fit's read the decoded samples back
    selection = extra["selection"]
    (segments,) = selection["segments"]
    trim = round(selection["common_trim_s"] / 0.01)
    lengths = {b - a for a, b in segments}
    assert len(segments) == cv_subset.CV_BLOCKS and lengths == {200} and selection["scored_samples"] == 800
    # first to last: the first segment starts where the kept samples do, the last ends where they end
    assert segments[0][0] == trim and segments[-1][1] == 2000 - trim
    assert all(b <= c for (_, b), (c, _) in zip(segments, segments[1:]))  # in time order, not overlapping
    assert extra["inputs"][0]["samples_raw"] == 2000  # params.json describes the whole record
    # the choice on 800 spread samples is the choice on all 2000
    whole = whole_choice[1]["selection"]
    assert whole["segments"] == [None] and whole["scored_samples"] == 2000 - 2 * trim
    assert (selection["cutoff_hz"], selection["prior"]) == (whole["cutoff_hz"], whole["prior"])


def test_the_default_fit_is_the_explicit_fit_of_the_options_it_chose(ever6, long_log, whole_choice):
    result, extra = whole_choice
    selection = extra["selection"]
    chosen = FitSettings(options=FAST, cutoff_hz=selection["cutoff_hz"], prior=selection["prior"])
    again, extra_again = identify(ever6, [long_log], [], chosen)
    assert extra["inputs"][0]["preprocessing"] == extra_again["inputs"][0]["preprocessing"]  # its own trim
    assert result.train.n_samples == again.train.n_samples
    # the same pass over the same samples (read back from the decoded copy: the same bits), the
    # same QP: equal to rounding at most (1e-9 relative is far below any parameter's std)
    np.testing.assert_allclose(result.phi, again.phi, rtol=1e-9, atol=1e-12)


def test_segments_are_spread_evenly_on_the_decimation_grid():
    segments = cv_subset.plan_segments(100_000, trim=1438, decimate=5, budget=12_000)
    assert len(segments) == cv_subset.CV_BLOCKS
    assert {b - a for a, b in segments} == {3000}
    assert all((a - 1438) % 5 == 0 for a, _ in segments)
    assert segments[0][0] == 1438 and 100_000 - 1438 - 5 < segments[-1][1] <= 100_000 - 1438
    gaps = np.diff([a for a, _ in segments])
    assert gaps.max() - gaps.min() <= 5  # even, to one decimation step
    with pytest.raises(InputError, match="score them whole"):
        cv_subset.plan_segments(12_000, trim=1438, decimate=5, budget=12_000)


def test_file_budgets_share_the_samples_by_length():
    assert cv_subset.file_budgets([3000, 4000], budget=12_000) == [None, None]  # all fit: every file whole
    shares = cv_subset.file_budgets([100_000, 300_000], budget=12_000)
    assert shares == [3000, 9000] and sum(shares) <= 12_000
    # a short file beside a long one is scored whole, the long one on its share
    assert cv_subset.file_budgets([2000, 1_000_000], budget=12_000) == [None, 11976]


def test_fold_groups_stay_contiguous_and_bounded():
    groups = passes.FoldGroups(limit=4)
    for k in range(11):
        groups.append(np.array([float(k)]))
    assert len(groups) <= 4 and sum(groups.counts) == 11
    # contiguous: each group sums a run of consecutive windows, in order
    starts = np.cumsum([0] + groups.counts[:-1])
    for group, start, count in zip(groups, starts, groups.counts):
        assert float(group[0]) == sum(range(start, start + count))


@pytest.mark.slow
def test_kinova_choice_on_spread_segments_is_the_choice_on_the_whole_logs(monkeypatch, tmp_path):
    """The Kinova Gen3 real logs (three current runs, two torque-sensor runs; files are the folds):
    scored on 3000 kept samples spread over the files, the same cut-off and prior as on all of them."""
    from tests.kinova import real_dir
    from tests.kinova_grid import setup

    if real_dir() is None:
        pytest.skip("Kinova Gen3 real logs not found (set SYSID_REAL_DIR to the folder holding kinova_gen3/)")
    for kind in ("current", "sensor"):
        (tmp_path / kind).mkdir()
        robot, train, _ = setup(kind, tmp_path / kind)
        monkeypatch.setattr(cv_subset, "SCORE_SAMPLES", 10**9)
        _, whole = identify(robot, train, [], FitSettings())
        monkeypatch.setattr(cv_subset, "SCORE_SAMPLES", 3000)
        _, subset = identify(robot, train, [], FitSettings())
        monkeypatch.undo()
        a, b = whole["selection"], subset["selection"]
        assert all(s is None for s in a["segments"]) and all(s is not None for s in b["segments"])
        assert (a["cutoff_hz"], a["prior"]) == (b["cutoff_hz"], b["prior"]), kind


@pytest.mark.slow
def test_kinova_choice_scored_at_the_kept_rate_is_the_log_rate_choice(monkeypatch, tmp_path):
    """The Kinova Gen3 real logs (about 1 kHz, decimated to 200 Hz): the low cut-offs' scoring at the
    kept rate (sysid.estimation.kept_rate) gives the cut-off and prior of scoring at the log's rate,
    and moves no score by more than the tie tolerance (measured: 1.1e-3 at most, 12 Hz, current)."""
    from sysid.estimation.select import TIE_TOLERANCE

    from tests.kinova import real_dir
    from tests.kinova_grid import setup

    if real_dir() is None:
        pytest.skip("Kinova Gen3 real logs not found (set SYSID_REAL_DIR to the folder holding kinova_gen3/)")
    for kind in ("current", "sensor"):
        (tmp_path / kind).mkdir()
        robot, train, _ = setup(kind, tmp_path / kind)
        _, kept = identify(robot, train, [], FitSettings())
        monkeypatch.setattr(cv_subset, "scoring_step", lambda spec, dt: 1)
        monkeypatch.setattr(passes, "scoring_step", lambda spec, dt: 1)
        _, logged = identify(robot, train, [], FitSettings())
        monkeypatch.undo()
        a, b = kept["selection"], logged["selection"]
        assert (a["cutoff_hz"], a["prior"]) == (b["cutoff_hz"], b["prior"]), kind
        moved = max(abs(a["scores_rmse_Nm"][k] / v - 1.0) for k, v in b["scores_rmse_Nm"].items() if v)
        assert moved < TIE_TOLERANCE, (kind, moved)


def test_segments_whose_margins_overlap_are_one_window_with_the_same_sums(ever6, monkeypatch):
    """At a low cut-off the segments' margins cover the gaps between them: one window for them all
    gives each segment's sums as its own window does, to the margins' 1e-6 settling."""
    from sysid.estimation.raw_store import RawStore
    from sysid.signals.filtering import Preprocessing

    reg = Regressor(ever6)
    ds = synthetic_dataset(ever6, reg.nominal(), seconds=8.0, dt=1e-3, noise=0.05, seed=4)
    spec, dt = Preprocessing(3.0, decimate=5), 1e-3
    trim = spec.trim_samples(dt)
    segments = cv_subset.plan_segments(ds.n_samples, trim, spec.decimate, 4000)
    with RawStore(ever6.joints) as store:
        store.fill([ds])
        windows = []
        real = cv_subset.chunk_parts
        monkeypatch.setattr(cv_subset, "chunk_parts", lambda *a, **k: windows.append(a[7]) or real(*a, **k))
        merged = cv_subset.segment_parts(reg, store, spec, dt, segments, trim)
        assert len(windows) == 1 and len(merged) == len(segments)  # one window, a part per segment
        monkeypatch.setattr(cv_subset, "_overlapping", lambda segs, margin: [[s] for s in segs])
        alone = cv_subset.segment_parts(reg, store, spec, dt, segments, trim)
    assert len(windows) == 1 + len(segments)
    for m, a in zip(merged, alone):
        assert m.n_samples == a.n_samples
        # the same kept samples, filtered with more of the log around them: within the margins' 1e-6
        np.testing.assert_allclose(m.ytt, a.ytt, rtol=1e-5, atol=1e-6 * np.abs(a.ytt).max())
        np.testing.assert_allclose(m.ttt, a.ttt, rtol=1e-5)


def test_a_segment_span_is_the_samples_its_windows_hold(ever6, monkeypatch):
    """segment_span counts what segment_parts' windows hold: overlapping segments once, their margins
    clipped to the log; the candidates' order over workers (costliest first) is by it."""
    from sysid.estimation.raw_store import RawStore
    from sysid.signals.filtering import Preprocessing

    reg = Regressor(ever6)
    ds = synthetic_dataset(ever6, reg.nominal(), seconds=12.0, dt=1e-3, noise=0.05, seed=4)
    with RawStore(ever6.joints) as store:
        store.fill([ds])
        windows: list = []
        real = cv_subset.chunk_parts
        monkeypatch.setattr(cv_subset, "chunk_parts", lambda *a, **k: windows.append(a[7]) or real(*a, **k))
        for cutoff in (3.0, 12.0, 40.0):  # one window over all, some merged, four apart
            spec, dt = Preprocessing(cutoff, decimate=5), 1e-3
            segments = cv_subset.plan_segments(ds.n_samples, 1438, spec.decimate, 6000)
            windows.clear()
            cv_subset.segment_parts(reg, store, spec, dt, segments, 1438)
            assert cv_subset.segment_span(ds.n_samples, spec, dt, segments) == sum(w.hi - w.lo for w in windows)
            if cutoff == 3.0:
                assert len(windows) == 1 and windows[0].hi - windows[0].lo == ds.n_samples  # the whole log
