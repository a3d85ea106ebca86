"""The barrier LMI fit (sysid.estimation.lmi_barrier) against CasADi's ipopt, and its fallback."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import sysid.estimation.consistency as cons
from sysid.estimation.lmi_barrier import solve_lmi_barrier
from sysid.model.physical import pseudo_inertia

from tests.estimation.test_consistency import _two_link_problem


def _objective(h, g, x):
    return 0.5 * x @ h @ x + g @ x


@settings(max_examples=15, derandomize=True, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_the_barrier_minimum_is_ipopts_or_lower_and_strictly_inside(seed):
    h, g, lower, upper, nominal = _two_link_problem(seed)
    answers = []
    with pytest.MonkeyPatch.context() as m:
        m.setattr(cons, "solve_lmi_barrier", lambda *args: answers.append(solve_lmi_barrier(*args)) or answers[-1])
        x = cons.solve_lmi(h, g, lower, upper, 2, nominal)
        assert answers[-1] is not None  # the barrier's own answer, not ipopt's
        m.setattr(cons, "solve_lmi_barrier", lambda *args: None)
        ref = cons.solve_lmi(h, g, lower, upper, 2, nominal)  # ipopt alone
    scale = max(1.0, abs(_objective(h, g, ref)))
    # one convex problem: the barrier's certified gap is 1e-14 of the scale, ipopt's tolerance
    # 1e-12 (and its bounds relaxed by 1e-8): never above ipopt's minimum by more than that
    assert _objective(h, g, x) <= _objective(h, g, np.clip(ref, lower, upper)) + 1e-9 * scale
    assert np.all(x >= lower)  # strictly feasible: the barrier never leaves the box
    for k in range(2):
        margin = cons._margin_phi(nominal[10 * k:10 * k + 10])
        assert np.linalg.eigvalsh(pseudo_inertia(x[10 * k:10 * k + 10] - margin))[0] > 0


def test_a_start_outside_the_box_is_left_to_ipopt(monkeypatch):
    h, g, lower, upper, nominal = _two_link_problem(0)
    box_lo, box_hi = lower.copy(), upper.copy()
    box_lo[0] = nominal[0] * 1.5  # the link's mass must exceed 1.5x its start: the start is outside
    margins = [cons._margin_phi(nominal[0:10]), cons._margin_phi(nominal[10:20])]
    assert solve_lmi_barrier(h, g, box_lo, box_hi, 2, nominal, margins, np.ones(22)) is None
    calls = []
    real = cons._solve_lifted
    monkeypatch.setattr(cons, "_solve_lifted", lambda *a: calls.append(1) or real(*a))
    x = cons.solve_lmi(h, g, box_lo, box_hi, 2, nominal)
    assert calls and x[0] >= box_lo[0] - 1e-7  # ipopt's bounds are relaxed by ~1e-8
    assert np.linalg.eigvalsh(pseudo_inertia(x[:10]))[0] > 0


def test_an_indefinite_hessian_is_left_to_ipopt():
    h, g, lower, upper, nominal = _two_link_problem(1)
    margins = [cons._margin_phi(nominal[0:10]), cons._margin_phi(nominal[10:20])]
    flat = h.copy()
    flat[:, 3] = flat[3, :] = 0.0  # no curvature along one parameter
    assert solve_lmi_barrier(flat, g, lower, upper, 2, nominal, margins, np.ones(22)) is None
    with pytest.raises(ValueError):
        solve_lmi_barrier(h, g, lower, upper, 2, nominal, margins[:1], np.ones(22))
