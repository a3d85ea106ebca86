"""The cut-off candidates' passes in forked workers (``workers`` > 1): the same fit as one after the other."""

from __future__ import annotations

import numpy as np

from sysid.estimation import FitOptions, FitSettings, identify


def test_candidates_in_forked_workers_give_the_same_fit(ever6, short_log):
    """The cut-off candidates' passes run one per worker: the same scores and parameters, bit for bit."""
    one, extra_one = identify(ever6, [short_log], [], FitSettings(options=FitOptions(consistency="none"), workers=1))
    two, extra_two = identify(ever6, [short_log], [], FitSettings(options=FitOptions(consistency="none"), workers=2))
    assert extra_one["selection"] == extra_two["selection"]
    assert np.array_equal(one.phi, two.phi)
