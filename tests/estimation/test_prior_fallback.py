"""A cross-validated prior whose fit fails falls back to the next-best weight, said in a warning."""

from __future__ import annotations

import pytest

from sysid.errors import SolverError
from sysid.estimation import FitOptions, FitSettings, identify, pipeline
from sysid.estimation.select import PRIOR_CANDIDATES


def _failing_for(weights, monkeypatch):
    real = pipeline.fit_normal_equations
    tried = []

    def fit(regressor, ne, bounds, options, base=None, **kwargs):
        tried.append(options.prior)
        if options.prior in weights or "all" in weights:
            raise SolverError("consistent (LMI) fit did not converge: ipopt says Maximum_Iterations_Exceeded")
        return real(regressor, ne, bounds, options, base=base, **kwargs)

    monkeypatch.setattr(pipeline, "fit_normal_equations", fit)
    return tried


def test_a_failed_chosen_prior_falls_back_to_the_next_best(ever6, short_log, monkeypatch):
    settings = FitSettings(options=FitOptions(consistency="none"))
    _, first = identify(ever6, [short_log], [], settings)
    chosen = first["selection"]["prior"]
    tried = _failing_for({chosen}, monkeypatch)
    result, extra = identify(ever6, [short_log], [], settings)
    selection = extra["selection"]
    cutoff = selection["cutoff_hz"]
    scores = {w: selection["scores_rmse_Nm"][f"{cutoff:g} Hz, prior {w:g}"] for w in PRIOR_CANDIDATES}
    runner = min((w for w in scores if w != chosen and scores[w] is not None), key=scores.get)
    assert tried == [chosen, runner]
    assert selection["prior"] == runner == result.options.prior
    assert any(w.startswith("fit-fallback:") and f"prior {runner:g}" in w for w in result.warnings)


def test_every_prior_failing_is_an_error_and_a_given_prior_is_not_replaced(ever6, short_log, monkeypatch):
    tried = _failing_for({"all"}, monkeypatch)
    with pytest.raises(SolverError, match="every prior tried"):
        identify(ever6, [short_log], [], FitSettings(options=FitOptions(consistency="none")))
    assert len(tried) == 1 + pipeline.MAX_PRIOR_FALLBACKS
    tried.clear()
    with pytest.raises(SolverError, match="every prior tried failed"):  # a given cut-off: the prior alone chosen
        identify(ever6, [short_log], [], FitSettings(options=FitOptions(consistency="none"), cutoff_hz=8.0))
    assert len(tried) == 1 + pipeline.MAX_PRIOR_FALLBACKS
    tried.clear()
    with pytest.raises(SolverError, match="did not converge"):
        identify(ever6, [short_log], [], FitSettings(options=FitOptions(consistency="none"), prior=0.01))
    assert tried == [0.01]

