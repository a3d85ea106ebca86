"""Base parameters by pivoted QR (sysid.regressor.base).

Expected counts, from the grouping rules for revolute serial chains (Khalil & Dombre; Gautier):
the first link of a chain, whose joint axis is fixed in the world and not vertical, keeps 3
inertial parameters (its inertia about the axis and its two first moments perpendicular to
it: gravity sees them); every further revolute link keeps 7 of 10 (its mass, its first moment
along its joint axis and one diagonal inertia fold into the links before it). Friction adds
2 per joint (viscous, Coulomb), each always identifiable. Consecutive axes in ever6 and
vsa_torso are never parallel, so no further grouping happens.
"""

from __future__ import annotations

import numpy as np
import pytest

from sysid.model import load_robot, robot_from_urdf
from sysid.regressor import Regressor, base_parameters, random_states

from tests.helpers import random_chain_urdf


def _expected(links_per_chain: list[int]) -> int:
    return sum(3 + 7 * (k - 1) + 2 * k for k in links_per_chain)


CASES = {
    # ever6 default: joints 1, 2, 4 of each arm -> 2 chains of 3 links: 2 * (3 + 14 + 6) = 46
    "ever6": (lambda: load_robot("ever6"), _expected([3, 3])),
    # ever6, all 12 joints -> 2 chains of 6: 2 * (3 + 35 + 12) = 100
    "ever6_all": (lambda: load_robot("ever6", joints=[]), _expected([6, 6])),
    # one arm, joint 1 only: Iyy about the axis, mx and mz (perpendicular to the horizontal axis), fv, fc
    "ever6_j1": (lambda: load_robot("ever6", joints=["r_joint1"]), 5),
    # vsa_torso: 2 chains of 4: 2 * (3 + 21 + 8) = 64
    "vsa_torso": (lambda: load_robot("vsa_torso"), _expected([4, 4])),
    # a random 5-joint chain with generic (non-vertical, non-parallel) axes: 3 + 28 + 10 = 41
    "random5": (lambda: robot_from_urdf(random_chain_urdf(5, seed=3)), _expected([5])),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_base_parameter_count_and_reproduction(name):
    build, expected = CASES[name]
    reg = Regressor(build())
    base = base_parameters(reg)
    assert base.rank == expected

    # On new random states (another seed) the base regressor has full column rank ...
    q, dq, ddq = random_states(reg, 300, seed=99)
    w = reg.stacked(q, dq, ddq)
    w_base = base.reduce(w)
    assert np.linalg.matrix_rank(w_base / np.linalg.norm(w_base, axis=0)) == base.rank
    # ... the full regressor has no more rank than that ...
    assert np.linalg.matrix_rank(w / np.maximum(np.linalg.norm(w, axis=0), 1e-300)) == base.rank
    # ... and reproduces the standard torques for any parameters, not only the nominal ones.
    rng = np.random.default_rng(1)
    for phi in (reg.nominal(), rng.standard_normal(reg.n_params)):
        tau = w @ phi
        # relative 1e-9: K comes from a least-squares solve on ~1e3 rows; its round-off is ~1e-13
        np.testing.assert_allclose(w_base @ base.to_base(phi), tau, rtol=0, atol=1e-9 * np.abs(tau).max())


def test_combinations_are_readable(ever6):
    base = base_parameters(Regressor(ever6.select(["r_joint1", "r_joint2"])))
    combos = base.combinations()
    assert len(combos) == base.rank == 14
    # the classic grouping: link 1's inertia about its axis absorbs link 2's inertia about joint 2's axis
    assert any(c.startswith("r_link1.Iyy") and "r_link2.Izz" in c for c in combos)
    assert base.E.shape == (14, 24) and set(base.to_dict()) == {"names", "combinations", "base_index", "E"}


def test_cached_pivots_give_the_same_base_parameters_and_survive_a_bad_entry(tmp_path, monkeypatch):
    """The pivoted QR is kept in the cache under its input's hash: a second call reads it and
    gives the same base parameters bit for bit; an entry that does not parse is recomputed."""
    import sysid.regressor.base as base_mod

    monkeypatch.setenv("SYSID_CACHE_DIR", str(tmp_path / "cache"))
    reg = Regressor(load_robot("ever6"))
    first = base_parameters(reg)  # computes and writes the entry
    entries = list((tmp_path / "cache").glob("pivots_*.json"))
    assert len(entries) == 1

    def not_again(a):
        raise AssertionError("the cached pivots were not used")

    monkeypatch.setattr(base_mod, "pivoted_qr", not_again)
    second = base_parameters(reg)  # from the entry: the factorisation is not run
    for a, b in ((first.E, second.E), (first.base_index, second.base_index), (first.K, second.K)):
        assert np.array_equal(a, b)
    assert first.condition_number == second.condition_number
    entries[0].write_text("{not json", encoding="utf-8")
    monkeypatch.undo()
    monkeypatch.setenv("SYSID_CACHE_DIR", str(tmp_path / "cache"))
    third = base_parameters(reg)
    assert np.array_equal(third.E, first.E)
    assert entries[0].read_text(encoding="utf-8").startswith("{\"diag\"")  # rewritten


def test_null_space_spans_what_the_base_parameters_cannot_see(ever6):
    """E N = 0 with N of full column rank p − r; the fit's projector built on it (scaled coordinates)
    is the projector onto the null space of E·diag(s) that a QR of its p × r transpose gives."""
    from sysid.estimation.fit import _null_projector

    base = Regressor(ever6).base
    null = base.null_space()
    p, r = len(base.standard_names), base.rank
    assert null.shape == (p, p - r) and np.linalg.matrix_rank(null) == p - r
    np.testing.assert_array_equal(base.E @ null, 0.0)  # -K then I: cancels exactly
    scale = np.exp(np.random.default_rng(3).uniform(-5.0, 3.0, p))  # spread like a fit's scales
    rows = np.linalg.qr((base.E * scale).T)[0]  # orthonormal identifiable directions, y = φ / s
    # two orthonormalisations of complementary spaces: equal to rounding (1e-15 on unit-norm entries)
    np.testing.assert_allclose(_null_projector(base, scale), np.eye(p) - rows @ rows.T, atol=1e-13)
