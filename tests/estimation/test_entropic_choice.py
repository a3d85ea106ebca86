"""The entropic prior under ``--prior auto`` (sysid.estimation.entropic_choice): its gate, its two
kinds of folds and its score."""

from __future__ import annotations

import math
import numpy as np
import pytest

from sysid.errors import InputError
from sysid.estimation import FitOptions, FitSettings, dataset_normal_equations
from sysid.estimation.bounds import physical_bounds
from sysid.estimation.entropic_choice import entropic_gate, entropic_scores, fold_kinds
from sysid.estimation.fit import qp_estimate
from sysid.model import load_robot
from sysid.regressor import Regressor
from sysid.signals.filtering import Preprocessing

from tests.helpers import consistent_truth, synthetic_dataset

#: Two weights only: each score is one entropic Newton fit per fold (6 folds here).
WEIGHTS = (1e-2, 1.0)


@pytest.fixture(scope="module")
def files():
    """Two 'files' of two time blocks each: a 12 s, 100 Hz ever6 log of a consistent truth cut in four."""
    robot = load_robot("ever6")
    reg = Regressor(robot)
    ds = synthetic_dataset(robot, consistent_truth(reg, seed=11), seconds=12.0, seed=12)
    spec = Preprocessing.default_for(0.01)
    parts: list = []
    dataset_normal_equations(reg, ds, spec, 0.01, parts=parts, part_size=300 * spec.decimate)
    parts = [p.pooled() for p in parts]
    assert len(parts) == 4
    return reg, [parts[:2], parts[2:]]


def test_the_gate_opens_on_one_way_joints_or_when_asked_and_never_for_a_given_weight():
    assert entropic_gate("auto", "auto", {"j2", "j1"}) == (True, entropic_gate("auto", "auto", {"j1", "j2"})[1])
    assert "j1, j2" in entropic_gate("auto", "auto", {"j2", "j1"})[1]
    assert entropic_gate("auto", "auto", set())[0] is False
    assert entropic_gate("entropic", "auto", set())[0] is True
    assert entropic_gate("euclidean", "auto", {"j1"})[0] is False
    assert entropic_gate("auto", 0.01, {"j1"})[0] is False  # a given weight: nothing to choose
    assert entropic_gate("entropic", 0.01, set())[0] is False


def test_settings_take_the_metric_from_either_place_and_refuse_a_conflict():
    assert FitSettings().prior_metric == "auto" and FitSettings().options.prior_metric == "euclidean"
    assert FitSettings(prior_metric="entropic").options.prior_metric == "entropic"
    assert FitSettings(options=FitOptions(prior_metric="entropic")).prior_metric == "entropic"
    with pytest.raises(InputError, match="prior metric"):
        FitSettings(options=FitOptions(prior_metric="entropic"), prior_metric="euclidean")
    with pytest.raises(InputError, match="--prior-metric"):
        FitSettings(prior_metric="riemann")


def test_fold_kinds_are_the_files_summed_and_every_block(files):
    _, by_file = files
    kinds = fold_kinds(by_file)
    assert set(kinds) == {"files", "blocks"} and len(kinds["files"]) == 2 and len(kinds["blocks"]) == 4
    assert kinds["files"][0].n_samples == by_file[0][0].n_samples + by_file[0][1].n_samples
    assert set(fold_kinds([by_file[0]])) == {"blocks"}  # one file: its blocks only
    assert fold_kinds([[by_file[0][0]]]) == {}  # one block: no fold


def test_the_score_is_the_root_of_the_mean_over_kinds_of_the_mean_relative_error(files):
    reg, by_file = files
    bounds = physical_bounds(reg.names)
    scores = entropic_scores(reg, by_file, bounds, FitOptions(), reg.base, WEIGHTS)
    assert set(scores) == set(WEIGHTS) and all(v is not None and 0 < v < 1 for v in scores.values())
    # by hand, for one weight: each held-out fold's ‖τ̂ − τ‖²/‖τ‖², averaged per kind, then over kinds
    options = FitOptions(prior=WEIGHTS[1], prior_metric="entropic")
    means = []
    for folds in fold_kinds(by_file).values():
        errs = []
        for k, held in enumerate(folds):
            rest = [f for i, f in enumerate(folds) if i != k]
            train = rest[0]
            for f in rest[1:]:
                train = train + f
            phi = qp_estimate(reg, train, bounds, options, reg.base)
            errs.append(float(np.sum(held.ssr(phi, raw=True)) / np.sum(held.ttt_raw)))
        means.append(np.mean(errs))
    # the same fits in the same order: equal to rounding
    assert scores[WEIGHTS[1]] == pytest.approx(math.sqrt(np.mean(means)), rel=1e-12)


def test_of_tied_pairs_the_largest_weight_is_kept_then_the_highest_cutoff():
    from sysid.estimation.entropic_choice import choose_entropic

    # 20 Hz / 1e-3 ties with 8 Hz / 0.1 (within 0.2 %): the larger weight wins; 12 Hz / 1 is 0.3 % off
    table = {(8.0, 0.1): 0.3979, (20.0, 1e-3): 0.3980, (12.0, 1.0): 0.3991, (30.0, 1e-4): None}
    assert choose_entropic(table) == (8.0, 0.1)
    assert choose_entropic({**table, (12.0, 0.1): 0.3983}) == (12.0, 0.1)  # same weight: the higher cut-off
    assert choose_entropic({(None, 1.0): 0.2, (None, 0.1): 0.1}) == (None, 0.1)  # a given cut-off
    with pytest.raises(InputError, match="no cross-validation candidate"):
        choose_entropic({(8.0, 0.1): None})
