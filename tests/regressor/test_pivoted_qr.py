"""sysid.regressor.pivoted_qr against LAPACK's geqp3 (scipy.linalg.qr with pivoting, single BLAS thread).

The base parameters must keep the columns LAPACK chose. They agree exactly where LAPACK's pivot is
not a tie; where two candidates' remainders are equal to the last bits (collinear remainders, e.g.
two links' first moments about one axis), either choice spans the same space and LAPACK's own pick
follows its BLAS kernel's rounding (it even changes with the thread count on baxter). So every
comparison asserts: the same rank; the same base columns, or a first difference at a tie (the two
columns' remainders, recomputed independently, equal to 1e-12) between two bases of one space.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from sysid.estimation.friction_select import FRICTION_CANDIDATES, wide_model
from sysid.model.registry import load_robot
from sysid.model.robot import robot_from_urdf
from sysid.regressor import FrictionModel, Regressor
from sysid.regressor.base import RANK_TOL, ZERO_COLUMN_RTOL, random_states
from sysid.regressor.pivoted_qr import pivoted_qr

from tests.export.engines import ERD_ARMS, VENDOR_MOTORS, erd_robots

threadpoolctl = pytest.importorskip("threadpoolctl")

#: Every friction set a fit builds a regressor for: --friction auto's candidates, with armature, none.
SETS = (*FRICTION_CANDIDATES, *(c + ("Ia",) for c in FRICTION_CANDIDATES), ())


def _scaled(regressor: Regressor) -> np.ndarray:
    """The matrix base_parameters factorises: the stacked regressor, columns scaled to unit norm."""
    p, n = regressor.n_params, regressor.n_joints
    w = regressor.stacked(*random_states(regressor, max(200, 4 * p // max(n, 1)), 0))
    scale = np.linalg.norm(w, axis=0)
    nonzero = scale > ZERO_COLUMN_RTOL * float(np.max(scale, initial=0.0))
    out = np.zeros_like(w)
    out[:, nonzero] = w[:, nonzero] / scale[nonzero]
    return out


def _rank(diag: np.ndarray) -> int:
    d = np.abs(diag)
    return int(np.sum(d > RANK_TOL * d[0]))


def _remainder(w: np.ndarray, chosen: np.ndarray, column: int) -> float:
    """‖column's remainder after projecting out the chosen columns‖ (an orthonormal basis by SVD)."""
    u, s, _ = np.linalg.svd(w[:, chosen], full_matrices=False)
    u = u[:, s > 1e-10 * s[0]] if len(chosen) else u[:, :0]
    x = w[:, column]
    return float(np.linalg.norm(x - u @ (u.T @ x)))


def compare(w: np.ndarray) -> str:
    """'exact' or 'tie at step k'; fails when the two differ otherwise."""
    with threadpoolctl.threadpool_limits(1):  # what the CLI runs with (sysid.threads)
        _, r, lapack = scipy.linalg.qr(w, mode="economic", pivoting=True)
    diag, ours = pivoted_qr(w)
    rank = _rank(np.diag(r))
    assert _rank(diag) == rank
    # |R_kk| agree to rounding (1e-12 of the first, the scale the rank test uses) up to the rank
    assert np.allclose(np.abs(diag[:rank]), np.abs(np.diag(r))[:rank], rtol=0, atol=1e-12 * abs(diag[0]))
    if set(ours[:rank]) == set(lapack[:rank]):
        return "exact"
    k = int(np.argmax(ours != lapack))
    a, b = _remainder(w, ours[:k], ours[k]), _remainder(w, ours[:k], lapack[k])
    # a tie: the remainders LAPACK and we chose between are equal to rounding (observed gaps <= 3e-15)
    assert abs(a - b) <= 1e-12 * max(a, b), (k, a, b)
    both = np.linalg.matrix_rank(np.hstack([w[:, ours[:rank]], w[:, lapack[:rank]]]), tol=1e-8)
    assert both == rank  # two bases of one column space
    return f"tie at step {k}"


def test_generic_matrices_pivot_exactly_as_lapack() -> None:
    """Columns of distinct norms, full rank and rank deficient: the same permutation, R to rounding."""
    rng = np.random.default_rng(7)
    for m, p, r in ((40, 12, 12), (300, 60, 60), (300, 60, 35), (50, 80, 50)):
        w = rng.standard_normal((m, r)) @ rng.standard_normal((r, p)) * rng.uniform(0.1, 10.0, p)
        with threadpoolctl.threadpool_limits(1):
            _, ref, lapack = scipy.linalg.qr(w, mode="economic", pivoting=True)
        diag, ours = pivoted_qr(w)
        rank = _rank(np.diag(ref))
        assert _rank(diag) == rank == r
        np.testing.assert_array_equal(ours[:rank], lapack[:rank])
        # R's diagonal to rounding of the largest (Householder QR is backward stable)
        np.testing.assert_allclose(diag[:rank], np.diag(ref)[:rank], rtol=0, atol=1e-12 * abs(ref[0, 0]))


def test_the_default_models_keep_lapacks_base_columns(ever6, vsa_torso) -> None:
    """The demo robot and the example-robot-data arms the tests fit (default friction): exact."""
    arms = [ever6] + [robot_from_urdf(erd_robots() / ERD_ARMS[a], VENDOR_MOTORS) for a in ("panda", "ur5", "ur3")]
    for robot in arms:
        assert compare(_scaled(Regressor(robot))) == "exact", robot.name
    assert compare(_scaled(Regressor(vsa_torso))).startswith(("exact", "tie"))


@pytest.mark.parametrize("terms", SETS[:4], ids=lambda t: ",".join(t))
def test_every_friction_set_of_the_demo_robot(ever6, terms) -> None:
    assert compare(_scaled(Regressor(ever6, FrictionModel.uniform(ever6.joints, terms)))).startswith(("exact", "tie"))


def _all_robots():
    robots = [load_robot(name) for name in ("ever6", "vsa_torso")] + [load_robot("ever6", joints=[])]
    for name, rel in ERD_ARMS.items():
        if name != "kinova":  # its continuous joints (RUBZ) are not supported
            robots.append(robot_from_urdf(erd_robots() / rel, VENDOR_MOTORS))
    return robots


@pytest.mark.slow
def test_every_robot_and_friction_set() -> None:
    """Bundled robots and every example-robot-data arm, each friction set and the wide auto model
    (about 2 min). Measured: 129 of 150 exact, the others ties (docs/methods.md, base parameters)."""
    outcomes = {}
    for i, robot in enumerate(_all_robots()):
        models = [FrictionModel.uniform(robot.joints, t) for t in SETS] + [wide_model(robot.joints)]
        for k, model in enumerate(models):
            outcomes[(i, robot.name, robot.dof, k)] = compare(_scaled(Regressor(robot, model)))
    exact = sum(v == "exact" for v in outcomes.values())
    print(f"{exact} of {len(outcomes)} exact; ties: {[k for k, v in outcomes.items() if v != 'exact']}")
    assert exact >= 0.75 * len(outcomes)
