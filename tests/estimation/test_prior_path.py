"""The prior path (sysid.estimation.prior_path) against one QP per weight."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from sysid.estimation.prior_path import solve_prior_path
from sysid.estimation.box_qp import solve_inside_bounds
from sysid.estimation.qp import QPProblem

WEIGHTS = (0.0, 1e-4, 1e-3, 1e-2, 1e-1, 1.0, 10.0)


def _problem(seed: int, p: int = 24, bounded: int = 6):
    """A least-squares Hessian with a weak direction, a diagonal prior, and the last ``bounded``
    variables >= 0 with a target that puts some of them on their bound."""
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(3 * p, p)) * np.exp(rng.uniform(-3, 3, p))  # badly scaled columns
    h0 = a.T @ a + 1e-9 * np.eye(p)
    target = rng.normal(size=p)
    g0 = -h0 @ target
    d = np.exp(rng.uniform(-2, 2, p)) * np.mean(np.diag(h0))
    nominal = rng.normal(size=p)
    lower = np.r_[np.full(p - bounded, -np.inf), np.zeros(bounded)]
    scale = np.exp(rng.uniform(-2, 2, p))
    return h0, g0, d, -d * nominal, lower, np.full(p, np.inf), scale


@settings(max_examples=25, derandomize=True, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_the_path_gives_each_weights_own_minimiser(seed):
    h0, g0, d, dg, lower, upper, scale = _problem(seed)
    path = solve_prior_path(h0, g0, d, dg, lower, upper, scale, WEIGHTS)
    assert path is not None and len(path) == len(WEIGHTS)
    for w, x in zip(WEIGHTS, path):
        alone = solve_inside_bounds(QPProblem(h0 + w * np.diag(d), g0 + w * dg, lower, upper, scale))
        assert x is not None
        # the same strictly convex problem by two eliminations (eigen-decomposition against
        # Cholesky): equal to rounding amplified by the weak direction's condition (1e-9 on the
        # diagonal here); measured at most 5e-11 of max|x| over 40 seeds
        assert np.max(np.abs(x - alone)) <= 1e-9 * np.max(np.abs(alone)), w
        assert np.all(x[lower == 0] >= 0)  # feasible exactly: the active set pins bounds


def test_the_path_declines_what_it_cannot_do():
    h0, g0, d, dg, lower, upper, scale = _problem(1)
    no_prior = d.copy()
    no_prior[0] = 0.0  # an unbounded variable without a prior: H_uu(w) is not P (M + w) P
    assert solve_prior_path(h0, g0, no_prior, dg, lower, upper, scale, WEIGHTS) is None
    everything = np.zeros_like(lower)  # every variable bounded: nothing to eliminate
    assert solve_prior_path(h0, g0, d, dg, everything, upper, scale, WEIGHTS) is None
    singular = h0.copy()
    singular[:, 0] = singular[0, :] = 0.0  # H₀,uu singular: the weight 0 has no eliminated answer
    assert solve_prior_path(singular, g0, d, dg, lower, upper, scale, WEIGHTS) is None
    assert solve_prior_path(singular, g0, d, dg, lower, upper, scale, WEIGHTS[1:]) is not None
