"""The identifiability check (sysid/estimation/identifiability.py) on simulated ever6 sums."""

from __future__ import annotations

import numpy as np
import pytest

from sysid.dataset import Dataset
from sysid.estimation.accumulate import dataset_normal_equations
from sysid.estimation.bounds import prior_sigma
from sysid.estimation.fit import prior_matrix
from sysid.estimation.identifiability import (COLLINEAR_R2, INFORMED_SHARE, REFERENCE_PRIOR, identifiability,
                                              text_lines)
from sysid.regressor import Regressor
from sysid.signals.filtering import Preprocessing

DT = 0.01


def _dataset(robot, reg, q, dq, ddq, seed: int = 1) -> Dataset:
    tau = reg.torque(q, dq, ddq, reg.nominal()) + 0.05 * np.random.default_rng(seed).standard_normal(q.shape)
    t = DT * np.arange(len(q))
    return Dataset(t=t, q=q, dq=dq, current=tau / robot.torque_per_amp(), tau=tau, names=robot.joints,
                   metadata={"robot": robot.name})


def _limits(robot):
    lim = robot.limit_arrays()
    return (np.where(np.isfinite(lim["lower"]), lim["lower"], -1.0),
            np.where(np.isfinite(lim["upper"]), lim["upper"], 1.0))


@pytest.fixture(scope="module")
def reg(ever6):
    return Regressor(ever6)


@pytest.fixture(scope="module")
def rich(ever6, reg):
    """Sums of 20 s of a five-harmonic motion over 90 % of every joint's range, both ways."""
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 20.0, DT)[:, None]
    lo, hi = _limits(ever6)
    q, dq, ddq = (np.zeros((len(t), ever6.dof)) + (lo + hi) / 2 * (k == 0) for k in range(3))
    for f in (0.13, 0.29, 0.47, 0.61, 0.83):
        w, phase, amp = 2 * np.pi * f, rng.uniform(0, 2 * np.pi, ever6.dof), 0.9 * (hi - lo) / 5
        q, dq, ddq = (q + amp * np.sin(w * t + phase), dq + amp * w * np.cos(w * t + phase),
                      ddq - amp * w * w * np.sin(w * t + phase))
    return dataset_normal_equations(reg, _dataset(ever6, reg, q, dq, ddq), Preprocessing.default_for(DT), DT)


@pytest.fixture(scope="module")
def one_way(ever6, reg):
    """Sums of one joint (l_joint1) ramping one way at 0.3 rad/s for 8 s, the others still."""
    lo, hi = _limits(ever6)
    n = 800
    q = np.tile((lo + hi) / 2, (n, 1))
    dq, ddq = np.zeros_like(q), np.zeros_like(q)
    k = ever6.joints.index("l_joint1")
    q[:, k] = lo[k] + 0.1 + 0.3 * DT * np.arange(n)
    dq[:, k] = 0.3
    return dataset_normal_equations(reg, _dataset(ever6, reg, q, dq, ddq), Preprocessing.default_for(DT), DT)


def test_rich_excitation_informs_almost_every_base_parameter(reg, rich):
    check = identifiability(reg, rich, reg.base, 1e-3)  # the weight --prior auto picks on ever6's optimized run
    # the two mz of the first links (their moment about the first, nearly vertical axis is seen only
    # through small gravity terms) are the only ones below 0.9; every direction is data-decided
    assert len(check.informed) >= 44 and len(check.names) == 46
    assert check.directions == () and np.nanmin(check.informed_share) > 0.5
    assert all(f.separable for f in check.friction)
    assert max(f.collinearity for f in check.friction) < 0.8  # two-way motion: q̇ against tanh(q̇/ε) ~0.6


def test_informed_share_is_the_posterior_variance_ratio_of_the_fit(reg, rich):
    """Against the definition computed directly on the standard parameters: cov(φ) = (A + P)⁻¹ (every
    ever6 parameter has a prior, so A + P is invertible), var(β_k) = (E cov Eᵀ)_kk, prior E P⁻¹ Eᵀ."""
    weight = 1e-2
    a = rich.weighted()[0]
    p = prior_matrix(reg.names, reg.nominal(), a, weight)[0]
    assert np.all(np.isfinite(prior_sigma(reg.names, reg.nominal())))
    e = reg.base.E
    post = np.diag(e @ np.linalg.inv(a + p) @ e.T)
    prior = np.diag(e @ np.diag(1.0 / np.diag(p)) @ e.T)
    check = identifiability(reg, rich, reg.base, weight)
    # two routes through matrices of condition ~1e8 (standard) and ~1e4 (base, prior-scaled): 1e-6 absolute
    np.testing.assert_allclose(check.informed_share, 1.0 - post / prior, atol=1e-6)
    # the directions' data/prior ratios are the generalised eigenvalues of (A_b, C0⁻¹) below 1, the
    # base coordinates' spectrum, though found on the standard parameters (relative 1e-6: two eigen-solvers)
    a_b = a[np.ix_(reg.base.base_index, reg.base.base_index)]
    c0 = e @ np.diag(1.0 / np.diag(p)) @ e.T
    mu = np.sort(np.linalg.eigvals(c0 @ a_b).real)
    ratios = [d.data_to_prior for d in check.directions]
    assert len(ratios) == int(np.sum(mu < 1.0)) > 0
    np.testing.assert_allclose(ratios, mu[:len(ratios)], rtol=1e-6)
    for d in check.directions:  # shares of a unit vector: at most 1 in total
        assert 0 < sum(share for _, share in d.dominant) <= 1 + 1e-12
    # more prior weight never increases the data's share
    heavier = identifiability(reg, rich, reg.base, 10 * weight)
    assert np.all(heavier.informed_share <= check.informed_share + 1e-12)
    assert len(heavier.directions) > len(check.directions)


def test_no_prior_measures_against_the_reference_weight(reg, rich):
    check = identifiability(reg, rich, reg.base, 0.0)
    assert check.reference and check.prior_weight == REFERENCE_PRIOR
    np.testing.assert_array_equal(check.informed_share,
                                  identifiability(reg, rich, reg.base, REFERENCE_PRIOR).informed_share)
    assert check.to_dict()["reference_prior"] is True


def test_one_way_slow_joint_flags_its_friction_and_leaves_inertia_to_the_prior(reg, one_way):
    still = {"l_joint2", "l_joint4", "r_joint1", "r_joint2", "r_joint4"}
    check = identifiability(reg, one_way, reg.base, 1e-3, one_way={"l_joint1"} | still, still=still)
    friction = {f.joint: f for f in check.friction}
    moving = friction["l_joint1"]
    # constant velocity: viscous q̇ and Coulomb tanh(q̇/ε) are both constant columns: R² = 1 to rounding
    assert not moving.separable and moving.one_way and moving.collinearity > COLLINEAR_R2
    assert set(moving.pair) == {"fv", "fc"} and "one way" in moving.reason() and "collinear" in moving.reason()
    assert all(not friction[j].separable and "does not move" in friction[j].reason() for j in still)
    # one joint at constant speed shows at most its own gravity and friction: most directions are the prior's
    assert len(check.directions) >= 30 and len(check.informed) <= 8
    inertial = {name for d in check.directions for name, _ in d.dominant if ".f" not in name}
    assert any(name.startswith("r_link") for name in inertial) and any(name.startswith("l_link") for name in inertial)
    block = check.to_dict()
    assert set(block["friction_not_separable"]) == still | {"l_joint1"}
    lines = text_lines(block)
    assert "l_joint1" in lines[-1] and f"> {100 * INFORMED_SHARE:g} %" in lines[0]


def test_refuses_sums_of_another_regressor(reg, rich):
    from sysid.errors import InputError

    other = rich.select(reg.names[:-1])
    with pytest.raises(InputError, match="columns"):
        identifiability(reg, other, reg.base, 1e-3)


def test_kinova_one_joint_trapezoid_run_leaves_friction_and_inertia_undetermined(tmp_path):
    """The real Kinova Gen3 joint_2_trapez log: joint 2 one way at a trapezoidal velocity, the others still."""
    from sysid.estimation.pipeline import FitSettings, check_identifiability
    from sysid.model import load_robot

    from tests.kinova import load_csv, motors_yaml, real_dir

    src = real_dir()
    if src is None:
        pytest.skip("the Kinova Gen3 real logs are not in ../shared/real (set SYSID_REAL_DIR)")
    from sysid.dataset import write_dataset

    write_dataset(load_csv(src / "joint_2_trapez.csv.gz", "current"), tmp_path / "trapez.mcap")
    robot = load_robot(src / "gen3_7dof.urdf", motors=motors_yaml(tmp_path), joints=[])
    block = check_identifiability(robot, [tmp_path / "trapez.mcap"],
                                  FitSettings(prior=1e-4, cutoff_hz=12.0))["identifiability"]
    friction = {f["joint"]: f for f in block["friction"]}
    assert friction["joint_2"]["one_way"] and friction["joint_2"]["collinearity_r2"] > COLLINEAR_R2
    assert set(block["friction_not_separable"]) == set(friction)  # joint 2 one-way, the others still
    assert all(friction[j]["still"] for j in friction if j != "joint_2")
    # one joint moving shows little of seven links' inertia: most directions are the prior's
    assert len(block["prior_decided"]) >= 25 and block["n_informed"] <= 10


def test_an_entropic_fit_is_checked_against_the_reference_prior_and_says_so(ever6, short_log):
    """The check's prior is the diagonal Euclidean one. A fit under the entropic prior records the check
    against the reference prior, and names its own metric; a Euclidean fit is checked at its weight."""
    from sysid.estimation import FitOptions, FitSettings, identify

    base = dict(options=FitOptions(consistency="none"), cutoff_hz=None, prior=0.01, delay="off", check_only=True)
    _, entropic = identify(ever6, [short_log], [], FitSettings(prior_metric="entropic", **base))
    _, euclidean = identify(ever6, [short_log], [], FitSettings(prior_metric="euclidean", **base))
    record, plain = entropic["identifiability"], euclidean["identifiability"]
    assert record["fit_prior_metric"] == "entropic" and record["reference_prior"] and "measured_against" in record
    assert "fit_prior_metric" not in plain and not plain["reference_prior"] and plain["prior_weight"] == 0.01
