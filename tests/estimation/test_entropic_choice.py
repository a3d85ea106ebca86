"""The entropic prior's weight by leave-one-block-out cross-validation (sysid.estimation.entropic_choice)."""

from __future__ import annotations

import pytest

from sysid.errors import InputError
from sysid.estimation import FitOptions, dataset_normal_equations
from sysid.estimation.bounds import physical_bounds
from sysid.estimation.entropic_choice import ENTROPIC_CANDIDATES, entropic_cv
from sysid.model import load_robot
from sysid.regressor import Regressor
from sysid.signals.filtering import Preprocessing

from tests.helpers import consistent_truth, synthetic_dataset


@pytest.fixture(scope="module")
def blocks():
    """Four time blocks of a 12 s, 100 Hz ever6 log of a consistent truth (white noise 0.05 N·m)."""
    robot = load_robot("ever6")
    reg = Regressor(robot)
    ds = synthetic_dataset(robot, consistent_truth(reg, seed=11), seconds=12.0, seed=12)
    spec = Preprocessing.default_for(0.01)
    parts: list = []
    whole = dataset_normal_equations(reg, ds, spec, 0.01, parts=parts, part_size=300 * spec.decimate)
    return reg, whole, [p.pooled() for p in parts]


def test_the_weight_is_a_candidate_and_every_score_is_recorded(blocks):
    reg, _, parts = blocks
    weight, record = entropic_cv(reg, parts, physical_bounds(reg.names), FitOptions(), reg.base)
    assert weight in ENTROPIC_CANDIDATES
    assert record["folds"] == len(parts) >= 3
    scores = {float(w): v for w, v in record["scores_rmse_Nm"].items()}
    assert all(v is not None and v > 0 for v in scores.values())
    # the rule: the largest weight within the tie tolerance (2e-3 relative) of the smallest score
    best = min(scores.values())
    assert scores[weight] <= best * (1 + 2e-3)
    assert all(v > best * (1 + 2e-3) for w, v in scores.items() if w > weight)


def test_one_block_is_refused_in_one_line(blocks):
    reg, whole, _ = blocks
    with pytest.raises(InputError, match="2 time blocks"):
        entropic_cv(reg, [whole.pooled()], physical_bounds(reg.names), FitOptions(), reg.base)
