"""The cut-off candidates' passes and the validation pass in forked workers (``workers`` > 1):
the same fit as one after the other."""

from __future__ import annotations

import numpy as np

from sysid.dataset import write_dataset
from sysid.estimation import FitOptions, FitSettings, identify
from sysid.regressor import Regressor

from tests.helpers import synthetic_dataset


def test_candidates_in_forked_workers_give_the_same_fit(ever6, short_log, tmp_path):
    """Every cut-off candidate runs in a worker (the files' statistics read in the parent), the
    validation pass beside the fit: the same scores, warnings, parameters and validation, bit for bit."""
    val = tmp_path / "val.mcap"
    write_dataset(synthetic_dataset(ever6, Regressor(ever6).nominal(), seconds=8.0, seed=9), val)
    one, extra_one = identify(ever6, [short_log], [val], FitSettings(options=FitOptions(consistency="none"), workers=1))
    two, extra_two = identify(ever6, [short_log], [val], FitSettings(options=FitOptions(consistency="none"), workers=2))
    assert extra_one["selection"] == extra_two["selection"]
    assert extra_one["validation_inputs"] == extra_two["validation_inputs"]
    assert one.warnings == two.warnings  # the data diagnostics: the same statistics either way
    assert np.array_equal(one.phi, two.phi)
    (_, m1), (_, m2) = one.validation[0], two.validation[0]
    assert m1.rmse_total == m2.rmse_total and np.array_equal(m1.rmse_per_joint, m2.rmse_per_joint)
