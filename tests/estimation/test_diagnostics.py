"""Data diagnostics before the fit: one-way motion, dead torque channels, locked joints that move."""

from __future__ import annotations

import numpy as np
import pytest

from sysid.dataset import Dataset
from sysid.errors import InputError
from sysid.estimation.diagnostics import LogStats, diagnose
from sysid.regressor.friction import FrictionModel


class _Robot:
    joints = ("a", "b")
    locked = {"c": 0.0}


def _stats(dq_a, tau_a, q_c_span=0.0, n=500):
    t = np.arange(n) * 0.01
    q = np.column_stack([np.cumsum(dq_a) * 0.01, np.sin(t), q_c_span * t / t[-1]])
    dq = np.column_stack([dq_a, np.cos(t), np.full(n, q_c_span / t[-1])])
    tau = np.column_stack([tau_a, np.sin(2 * t), np.zeros(n)])
    ds = Dataset(t=t, q=q, dq=dq, current=np.zeros_like(q), tau=tau, names=("a", "b", "c"))
    stats = LogStats("run.mcap")
    for lo in (0.0, 2.0, 4.0):  # in blocks, as the fit streams them
        stats.update(ds.slice_time(lo, lo + 2.0 - 1e-9))
    assert stats.n == n
    return stats


FRICTION = FrictionModel.uniform(("a", "b"), ("fv", "fc", "fo"))


def test_one_way_motion_names_the_inseparable_terms():
    n = 500
    warnings = diagnose([_stats(np.full(n, 0.4), np.linspace(0, 1, n))], _Robot(), FRICTION)
    one_way = [w for w in warnings if w.startswith("one-way: a ")]
    assert one_way and "Coulomb and offset of a are not separable" in one_way[0]
    assert not any(w.startswith("one-way: b ") for w in warnings)  # b moves both ways


def test_both_ways_is_quiet():
    n = 500
    dq = 0.4 * np.sin(np.linspace(0, 12, n))
    assert not any(w.startswith("one-way") for w in diagnose([_stats(dq, dq)], _Robot(), FRICTION))


def test_constant_torque_channel_is_refused():
    n = 500
    with pytest.raises(InputError, match="torque of a is constant"):
        diagnose([_stats(0.4 * np.sin(np.linspace(0, 12, n)), np.zeros(n))], _Robot(), FRICTION)


def test_locked_joint_that_moves_is_named():
    n = 500
    dq = 0.4 * np.sin(np.linspace(0, 12, n))
    warnings = diagnose([_stats(dq, dq, q_c_span=1.58)], _Robot(), FRICTION)
    assert any(w.startswith("locked-moves: c ") and "1.58 rad" in w for w in warnings)


def test_slow_joint_cannot_separate_viscous_and_coulomb():
    n = 500
    dq = 0.1 * np.sin(np.linspace(0, 12, n))  # below 4 x the 0.05 rad/s Coulomb scale
    warnings = diagnose([_stats(dq, dq)], _Robot(), FRICTION)
    assert any(w.startswith("slow: a ") for w in warnings)
