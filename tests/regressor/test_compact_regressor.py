"""The compact regressor (structural non-zeros, base columns per row) against the whole one."""

from __future__ import annotations

import numpy as np
import pytest

from sysid.model import load_robot, robot_from_urdf
from sysid.regressor import FrictionModel, Regressor
from sysid.regressor.base import random_states

from tests.helpers import random_chain_urdf


def _robots():
    yield "ever6 default", load_robot("ever6"), None
    yield "ever6 all 12", load_robot("ever6", joints=[]), None
    yield "ever6 all terms", load_robot("ever6", joints=[]), ("fv", "fc", "fo", "Ia")
    yield "vsa_torso", load_robot("vsa_torso"), ("fv", "fc", "Ia")


@pytest.mark.parametrize("case", list(_robots()), ids=lambda c: c[0])
def test_compact_entries_are_the_regressor_entries_and_rebuild_it(case):
    _, robot, terms = case
    reg = Regressor(robot, None if terms is None else FrictionModel.uniform(robot.joints, terms))
    q, dq, ddq = random_states(reg, 150, seed=11)  # not the probe states of the layout
    y = reg.matrix(q, dq, ddq)
    z = reg.compact(q, dq, ddq, backend="pinocchio")
    lay = reg.layout
    assert z.shape == (150, lay.nnz)
    # bit for bit: the same pinocchio numbers, gathered
    assert np.array_equal(z, y.reshape(150, -1)[:, lay.flat])
    # the compiled kernel (when a C compiler is there): same algebra, other rounding (~3e-16)
    z_kernel = reg.compact(q, dq, ddq, backend="auto")
    np.testing.assert_allclose(z_kernel, z, rtol=0, atol=1e-13 * np.max(np.abs(z)))
    # every non-zero entry of Y lies on its row's support
    for j, support in enumerate(lay.support):
        off = np.setdiff1d(np.arange(reg.n_params), support)
        assert np.all(y[:, j, off] == 0.0)
    # rows rebuilt from base columns: rounding of the fixed combinations only (~1e-15 relative)
    np.testing.assert_allclose(reg.expand(z), y, rtol=0, atol=1e-12 * np.max(np.abs(y)))
    # the friction entries alone (the kept-rate scoring evaluates them at every sample): the same
    # numbers; exactly the entries of friction parameters (the layout keeps those the base needs)
    entries, columns = reg.friction_entries
    assert np.array_equal(reg.friction_compact(q, dq, ddq), z[:, entries])
    is_friction = lay.flat % reg.n_params >= reg.n_inertial
    assert np.array_equal(entries, np.flatnonzero(is_friction)) and len(set(columns)) == len(columns)


def test_ever6_layout_is_reduced_to_base_columns():
    reg = Regressor(load_robot("ever6", joints=[]))
    lay = reg.layout
    assert lay.reduced
    assert [len(c) for c in lay.support] == [54, 50, 39, 30, 19, 10] * 2  # own arm's downstream links only
    assert [len(c) for c in lay.columns] == [40, 37, 30, 23, 16, 9] * 2
    assert lay.nnz == 310


def test_random_chain_with_unaligned_axes():
    robot = robot_from_urdf(random_chain_urdf(5, seed=3))
    reg = Regressor(robot, FrictionModel.uniform(robot.joints, ("fv", "fc", "fo")))
    q, dq, ddq = random_states(reg, 80, seed=5)
    y = reg.matrix(q, dq, ddq)
    np.testing.assert_allclose(reg.expand(reg.compact(q, dq, ddq)), y, rtol=0, atol=1e-12 * np.max(np.abs(y)))


def test_compact_checks_shapes(ever6):
    reg = Regressor(ever6)
    with pytest.raises(ValueError, match="same shape"):
        reg.compact(np.zeros((3, ever6.dof)), np.zeros((2, ever6.dof)), np.zeros((3, ever6.dof)))
    with pytest.raises(ValueError, match="backend"):
        reg.compact(np.zeros((3, ever6.dof)), np.zeros((3, ever6.dof)), np.zeros((3, ever6.dof)), backend="fast")


@pytest.mark.parametrize("shared_raw", [False, True])
def test_pooled_compact_sums_are_the_per_joint_sums_pooled(ever6, shared_raw):
    """``compact_normal_equations(..., pooled=True)`` gives what ``.pooled()`` of the per-joint sums
    gives, to rounding (1e-12 relative: the same products, summed in another order)."""
    from sysid.regressor.normal_equations import POOLED, compact_normal_equations

    reg = Regressor(ever6)
    q, dq, ddq = random_states(reg, 40, seed=3)
    z = reg.compact(q, dq, ddq)
    rng = np.random.default_rng(4)
    tau, tau_raw = rng.standard_normal((40, ever6.dof)), rng.standard_normal((40, ever6.dof))
    z_raw = z if shared_raw else reg.compact(q + 0.01, dq, ddq)
    args = (tuple(reg.names), tuple(ever6.joints), reg.layout, z, tau, z_raw, tau_raw)
    want, got = compact_normal_equations(*args).pooled(), compact_normal_equations(*args, pooled=True)
    assert got.joints == (POOLED,) and got.n_samples == want.n_samples == 40
    assert (got.yty_raw is got.yty) is shared_raw
    for key in ("yty", "ytt", "ttt", "yty_raw", "ytt_raw", "ttt_raw", "sum_raw"):
        a, b = getattr(got, key), getattr(want, key)
        assert a.shape == b.shape
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * float(np.max(np.abs(b))), err_msg=key)


def test_summed_adds_parts_in_order_and_refuses_none(ever6):
    """``summed`` is the parts added one after the other (the same numbers as ``a + b + c``)."""
    from sysid.errors import InputError
    from sysid.regressor.normal_equations import compact_normal_equations, summed

    reg = Regressor(ever6)
    parts = []
    for seed in range(3):
        q, dq, ddq = random_states(reg, 20, seed=seed)
        z = reg.compact(q, dq, ddq)
        tau = np.random.default_rng(seed).standard_normal((20, ever6.dof))
        parts.append(compact_normal_equations(tuple(reg.names), tuple(ever6.joints), reg.layout, z, tau, z, tau))
    total, by_hand = summed(parts), parts[0] + parts[1] + parts[2]
    assert total.n_samples == 60 and np.array_equal(total.yty, by_hand.yty) and np.array_equal(total.ytt, by_hand.ytt)
    assert summed(parts[:1]) is parts[0]
    with pytest.raises(InputError, match="at least one"):
        summed([])
