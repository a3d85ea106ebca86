"""The entropic (log-det) prior (sysid.estimation.entropic) and its weight by evidence (sysid.estimation.evidence)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sysid.errors import InputError
from sysid.estimation.consistency import _phi_of_pseudo
from sysid.estimation.entropic import consistent_nominal, divergence, divergence_terms, solve_entropic
from sysid.estimation.evidence import evidence_update
from sysid.estimation.fit import FitOptions
from sysid.model.physical import pseudo_inertia


def _link(rng) -> np.ndarray:
    a = rng.normal(size=(4, 4))
    return _phi_of_pseudo(a @ a.T + 0.1 * np.eye(4))


def _links(rng, n: int, extra: int = 2) -> np.ndarray:
    return np.concatenate([_link(rng) for _ in range(n)] + [np.zeros(extra)])


def _rigid(rng) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    rot = q * np.sign(np.diag(r))
    if np.linalg.det(rot) < 0:
        rot[:, 0] *= -1
    t = np.eye(4)
    t[:3, :3], t[:3, 3] = rot, rng.normal(size=3)
    return t


def test_zero_at_the_nominal_and_positive_elsewhere():
    rng = np.random.default_rng(0)
    nominal, other = _links(rng, 3), _links(rng, 3)
    assert abs(divergence(nominal, nominal, 3)) < 1e-12  # log dets of O(1) matrices: round-off
    assert divergence(other, nominal, 3) > 0
    flat = nominal.copy()
    flat[:10] = _phi_of_pseudo(np.diag([1.0, 1.0, 0.0, 1.0]))  # on the cone's boundary
    assert divergence(flat, nominal, 3) == np.inf


@settings(max_examples=25, derandomize=True, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_the_same_after_a_rigid_change_of_link_frame(seed):
    # P → T P Tᵀ for a homogeneous transform T (det 1): log det and tr(P₀⁻¹P) unchanged
    rng = np.random.default_rng(seed)
    phi, nominal = _links(rng, 2), _links(rng, 2)
    moved = phi.copy()
    moved_nominal = nominal.copy()
    for k in range(2):
        t = _rigid(rng)
        moved[10 * k:10 * k + 10] = _phi_of_pseudo(t @ pseudo_inertia(phi[10 * k:10 * k + 10]) @ t.T)
        moved_nominal[10 * k:10 * k + 10] = _phi_of_pseudo(t @ pseudo_inertia(nominal[10 * k:10 * k + 10]) @ t.T)
    value = divergence(phi, nominal, 2)
    # a few log dets and traces of matrices of condition <= ~1e4: 1e-9 relative
    assert divergence(moved, moved_nominal, 2) == pytest.approx(value, rel=1e-9, abs=1e-10)


def test_gradient_and_hessian_match_finite_differences():
    rng = np.random.default_rng(3)
    phi, nominal = _links(rng, 2), _links(rng, 2)
    scale = rng.uniform(0.5, 2.0, size=22)
    _, grad, hess = divergence_terms(phi, nominal, 2, scale)
    step = 1e-6
    for i in range(20):
        e = np.zeros(22)
        e[i] = step * scale[i]
        fd = (divergence(phi + e, nominal, 2) - divergence(phi - e, nominal, 2)) / (2 * step)
        # central differences: O(step²) truncation plus 1e-16/step round-off of an O(10) value
        assert fd == pytest.approx(grad[i], rel=1e-6, abs=1e-7)
        g_plus = divergence_terms(phi + e, nominal, 2, scale)[1]
        g_minus = divergence_terms(phi - e, nominal, 2, scale)[1]
        k = i // 10
        np.testing.assert_allclose((g_plus - g_minus)[10 * k:10 * k + 10] / (2 * step), hess[k][i % 10],
                                   rtol=1e-5, atol=1e-6)


def test_an_inconsistent_nominal_is_projected_and_a_consistent_one_kept():
    rng = np.random.default_rng(4)
    good = _link(rng)
    bad = good.copy()
    bad[4] = bad[6] + bad[9] + 0.5  # Ixx > Iyy + Izz: a triangle inequality fails
    fixed, changed = consistent_nominal(np.concatenate([good, bad]), 2)
    assert changed == [1]
    np.testing.assert_array_equal(fixed[:10], good)
    assert np.linalg.eigvalsh(pseudo_inertia(fixed[10:]))[0] > 0


@settings(max_examples=10, derandomize=True, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), weight=st.sampled_from([1e-3, 1e-1, 10.0]))
def test_the_fit_is_inside_the_cone_and_stationary(seed, weight):
    # data pulling a link outside the cone (its target is indefinite): the answer stays strictly inside
    rng = np.random.default_rng(seed)
    nominal = _links(rng, 2)
    target = nominal.copy()
    target[:10] = _phi_of_pseudo(np.diag([1.0, -0.5, 0.2, 1.0]))
    y = rng.normal(size=(60, 22))
    h = y.T @ y
    g = -h @ target
    lower = np.full(22, -np.inf)
    lower[20:] = 0.0  # two "friction" parameters >= 0
    upper = np.full(22, np.inf)
    x = solve_entropic(h, g, lower, upper, 2, nominal, weight, np.ones(22))
    for k in range(2):
        assert np.linalg.eigvalsh(pseudo_inertia(x[10 * k:10 * k + 10]))[0] > 0
    assert np.all(x[20:] > 0)
    _, grad, _ = divergence_terms(x, nominal, 2)
    full = h @ x + g
    full[:20] += weight * grad
    free = np.arange(20)  # the links are interior: their gradient vanishes (the barrier's gap ~1e-13 of f)
    assert np.max(np.abs(full[free])) <= 1e-5 * max(1.0, np.max(np.abs(g)))


def test_evidence_update_counts_well_determined_parameters():
    # a prior of weight w ~ 0 leaves every parameter to the data: γ → k; a huge weight: γ → 0
    from sysid.regressor.normal_equations import NormalEquations

    rng = np.random.default_rng(5)
    names = tuple(f"l{k}.{p}" for k in range(2) for p in ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz",
                                                            "Izz"))
    nominal = _links(rng, 2, extra=0)
    y = rng.normal(size=(400, 20))
    tau = y @ nominal + 0.1 * rng.normal(size=400)
    yty, ytt = (y.T @ y)[None], (y.T @ tau)[None]
    ne = NormalEquations(names, ("j",), yty, ytt, np.array([tau @ tau]), yty, ytt, np.array([tau @ tau]),
                         np.array([tau.sum()]), 400)
    phi = np.linalg.solve(y.T @ y, y.T @ tau)
    _, small = evidence_update(ne, phi, nominal, 1e-9)
    _, large = evidence_update(ne, nominal + 1e-3, nominal, 1e9)
    assert small["gamma"] == pytest.approx(20, abs=0.01)  # λ tr(M⁻¹H) ~ 1e-9 · O(1)
    assert large["gamma"] < 0.01


def test_prior_metric_is_validated():
    with pytest.raises(InputError, match="--prior-metric"):
        FitOptions(prior_metric="riemann")
