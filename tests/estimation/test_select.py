"""Cross-validation scores of :mod:`sysid.estimation.select`: every prior weight at once."""

from __future__ import annotations

import numpy as np
import pytest

from sysid.estimation.bounds import physical_bounds
from sysid.estimation.fit import FitOptions
from sysid.estimation.select import PRIOR_CANDIDATES, cv_score, cv_scores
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


def test_too_few_blocks_is_one_clear_error(ever6):
    from sysid.errors import InputError

    reg, folds = _folds(ever6, 0, n_folds=1)
    with pytest.raises(InputError, match="at least 2"):
        cv_scores(reg, folds, physical_bounds(reg.names), FitOptions(), reg.base, (0.0, 1.0))
