"""Cross-validation scores of :mod:`sysid.estimation.select`: every prior weight at once."""

from __future__ import annotations

import numpy as np
import pytest

from sysid.estimation.bounds import physical_bounds
from sysid.estimation.fit import FitOptions
from sysid.estimation.select import PRIOR_CANDIDATES, cv_fold_ssr, cv_score, cv_scores, pooled_rmse
from sysid.regressor import Regressor
from sysid.regressor.normal_equations import normal_equations_of


def _folds(robot, seed: int, n_folds: int = 4, samples: int = 160):
    """Normal equations of ``n_folds`` blocks of random states, torque from perturbed nominal
    parameters plus noise (so the prior has something to pull against)."""
    reg = Regressor(robot)
    rng = np.random.default_rng(seed)
    lim = robot.limit_arrays()
    phi = reg.nominal() * (1.0 + 0.3 * rng.standard_normal(reg.n_params))
    folds = []
    for _ in range(n_folds):
        q = rng.uniform(lim["lower"], lim["upper"], (samples, robot.dof))
        dq, ddq = rng.normal(0.0, 1.0, (2, samples, robot.dof))
        y = reg.matrix(q, dq, ddq)
        tau = y @ phi + rng.normal(0.0, 0.5, (samples, robot.dof)) - reg.known_torque(ddq)
        folds.append(normal_equations_of(reg.names, robot.joints, y, tau, y, tau))
    return reg, folds


@pytest.mark.parametrize("seed", [0, 1])
def test_all_priors_at_once_score_as_one_by_one(ever6, seed):
    reg, folds = _folds(ever6, seed)
    bounds = physical_bounds(reg.names)
    options = FitOptions(consistency="none", weighting="none")
    together = cv_scores(reg, folds, bounds, options, reg.base, PRIOR_CANDIDATES)
    assert list(together) == list(PRIOR_CANDIDATES)
    for w in PRIOR_CANDIDATES:
        alone = cv_score(reg, folds, bounds, FitOptions(consistency="none", weighting="none", prior=w), reg.base)
        # the same QPs (scales and projector shared, not recomputed): equal to rounding of the
        # active set's Cholesky solves, 1e-12 relative on an RMSE of ~0.5-1 N·m
        assert together[w] == pytest.approx(alone, rel=1e-12), w
    # and the weights matter: the scores are not all one number
    assert max(together.values()) > 1.01 * min(together.values())


def test_fold_by_fold_scores_pool_to_the_choice_score(ever6):
    """cv_fold_ssr (the delay choice's per-fold scores) pools to cv_scores' number for the same weight,
    under the entropic metric too (the choice scores Euclidean fits)."""
    reg, folds = _folds(ever6, 2)
    bounds = physical_bounds(reg.names)
    for metric in ("euclidean", "entropic"):
        options = FitOptions(consistency="none", weighting="none", prior_metric=metric)
        together = cv_scores(reg, folds, bounds, options, reg.base, (0.0, 1e-2))
        for w in (0.0, 1e-2):
            per_fold = cv_fold_ssr(reg, folds, bounds, options, reg.base, w)
            assert [n for _, n in per_fold] == [f.n_samples * reg.n_joints for f in folds]
            # the same QP per fold, solved by one Cholesky instead of the prior path's eigen-decomposition:
            # equal to rounding (1e-10 relative on an RMSE of ~0.5-1 N·m)
            assert pooled_rmse(per_fold) == pytest.approx(together[w], rel=1e-10), (metric, w)


def test_too_few_blocks_is_one_clear_error(ever6):
    from sysid.errors import InputError

    reg, folds = _folds(ever6, 0, n_folds=1)
    with pytest.raises(InputError, match="at least 2"):
        cv_scores(reg, folds, physical_bounds(reg.names), FitOptions(), reg.base, (0.0, 1.0))


def test_choose_breaks_ties_toward_the_highest_cutoff_then_the_largest_prior():
    from sysid.estimation.select import TIE_TOLERANCE, choose

    table = {(3.0, 10.0): 1.0, (5.0, 10.0): 1.0 + 1e-5, (12.0, 1.0): 1.0 + 0.5 * TIE_TOLERANCE,
             (12.0, 10.0): 1.0 + 0.9 * TIE_TOLERANCE, (12.0, 0.1): 1.0 + 2 * TIE_TOLERANCE,
             (20.0, 10.0): 1.0 + 3 * TIE_TOLERANCE, (40.0, 0.0): None}
    assert choose(table) == (12.0, 10.0)  # 20 Hz is beyond the tolerance, 12 Hz's prior 10 within it
    assert choose(table, tolerance=0.0) == (3.0, 10.0)  # no tolerance: the smallest score
    # a clear winner stays the winner (the Kinova logs: leads of 0.9 % and 2.8 %)
    assert choose({(8.0, 0.1): 2.536, (12.0, 0.1): 2.559, (12.0, 1.0): 2.594}) == (8.0, 0.1)
    assert choose({(None, 0.0): 2.0, (None, 1.0): 2.0 * (1 + 1e-4)}) == (None, 1.0)  # the prior alone
