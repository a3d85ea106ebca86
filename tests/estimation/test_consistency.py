"""Pseudo-inertia checks and the LMI-consistent fit (sysid.estimation.consistency)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from hypothesis import given, settings
from hypothesis import strategies as st

from sysid.estimation import FitOptions, dataset_normal_equations, default_bounds, fit_normal_equations
from sysid.estimation.consistency import _theta_of_phi
from sysid.model.physical import link_consistency, pseudo_inertia
from sysid.regressor import Regressor
from sysid.signals import Preprocessing

from tests.helpers import random_rotation, synthetic_dataset


@settings(max_examples=40, derandomize=True, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_pseudo_inertia_of_a_real_body_is_positive_definite(seed):
    rng = np.random.default_rng(seed)
    a, b = rng.uniform(0.01, 1, 2)
    c = rng.uniform(abs(a - b) + 1e-3, a + b - 1e-3)
    rot = random_rotation(rng)
    inertia = pin.Inertia(rng.uniform(0.1, 5), rng.uniform(-1, 1, 3), rot @ np.diag([a, b, c]) @ rot.T)
    phi = inertia.toDynamicParameters()
    assert np.linalg.eigvalsh(pseudo_inertia(phi)).min() > 0
    # the log-Cholesky coordinates exist and are finite for every consistent link
    assert np.all(np.isfinite(_theta_of_phi(phi)))
    # triangle inequality broken (c > a + b): not a body, and the check says so
    bad = pin.Inertia(1.0, np.zeros(3), np.diag([a, b, a + b + 0.5])).toDynamicParameters()
    assert not link_consistency(("x",), bad)[0].consistent


def test_lmi_fit_makes_every_link_consistent(ever6):
    reg = Regressor(ever6)
    rng = np.random.default_rng(3)
    phi = reg.nominal().copy()
    phi[: reg.n_inertial] *= 1 + 0.15 * rng.standard_normal(reg.n_inertial)  # an inconsistent "truth"
    ds = synthetic_dataset(ever6, phi, seconds=30.0, seed=5)
    ne = dataset_normal_equations(reg, ds, Preprocessing.default_for(0.01), 0.01)
    bounds = default_bounds(reg.names, reg.nominal(), 0.3)
    plain = fit_normal_equations(reg, ne, bounds, FitOptions())
    lmi = fit_normal_equations(reg, ne, bounds, FitOptions(consistency="lmi"))
    assert not plain.physically_consistent  # the data pull some links outside the physical set
    assert lmi.physically_consistent and all(c.consistent for c in lmi.consistency)
    cost = lmi.consistency_cost
    # enforcing consistency can only cost training RMSE (up to ipopt's tolerance), and reports how much
    assert cost["rmse_increase"] >= -1e-6 and cost["rmse_total_lmi"] == lmi.train.rmse_total
    assert np.all(lmi.phi >= bounds.lower - 1e-7) and np.all(lmi.phi <= bounds.upper + 1e-7)


def test_inconsistent_prior_does_not_crash_the_consistent_fit(tmp_path):
    """Issue 12: a CAD URDF whose inertia breaks the triangle inequality (as Kinova's shipped
    gen3_7dof.urdf does) used to raise LinAlgError from the LMI start point. Now the fit starts
    from the nearest consistent link, ends consistent, and names the inconsistent prior."""
    from sysid.estimation import physical_bounds
    from sysid.estimation.consistency import nearest_consistent
    from sysid.model import load_robot

    from tests.helpers import random_chain_urdf

    text = random_chain_urdf(3, seed=11)
    head, _, tail = text.partition('<link name="l2"><inertial>')
    inertia_at = tail.index('<inertia ')
    end = tail.index("/>", inertia_at)
    tail = tail[:inertia_at] + '<inertia ixx="0.2" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"' + tail[end:]
    path = tmp_path / "bad.urdf"
    path.write_text(head + '<link name="l2"><inertial>' + tail)
    robot = load_robot(path, joints=[])
    reg = Regressor(robot)
    nominal = reg.nominal()
    assert not link_consistency(robot.link_names, nominal)[1].consistent  # ixx > iyy + izz
    projected = nearest_consistent(nominal[10:20])
    assert np.linalg.eigvalsh(pseudo_inertia(projected)).min() > 0
    truth = nominal.copy()
    truth[10:20] = projected
    from sysid.dataset import Dataset

    from tests.helpers import smooth_motion

    t, q, dq, ddq = smooth_motion(robot, 20.0, 0.01, 2)
    tau = reg.torque(q, dq, ddq, truth) + 0.02 * np.random.default_rng(0).standard_normal(q.shape)
    ds = Dataset(t=t, q=q, dq=dq, current=np.zeros_like(q), tau=tau, names=robot.joints)
    ne = dataset_normal_equations(reg, ds, Preprocessing.default_for(0.01), 0.01)
    result = fit_normal_equations(reg, ne, physical_bounds(reg.names), FitOptions(consistency="lmi", prior=1e-3))
    assert result.physically_consistent
    assert any(w.startswith("prior-inconsistent") and "l2" in w for w in result.warnings)
    # the move from nominal is reported in prior sigmas for every inertial parameter
    assert set(result.prior["move_sigma"]) >= set(reg.names[: reg.n_inertial])


def _two_link_problem(seed: int):
    """A random least-squares problem over two links and two friction terms, pulled outside the cone."""
    rng = np.random.default_rng(seed)
    links = []
    for _ in range(2):
        m, c = rng.uniform(0.5, 3.0), rng.normal(scale=0.05, size=3)
        inertia = np.diag(rng.uniform(0.01, 0.05, size=3))
        links.append(np.r_[m, m * c, inertia[0, 0], 0.0, inertia[1, 1], 0.0, 0.0, inertia[2, 2]])
    nominal = np.r_[links[0], links[1], 0.1, 0.2]
    a = rng.normal(size=(80, 22))
    h = a.T @ a
    target = nominal + rng.normal(scale=0.3, size=22) * np.abs(nominal).clip(0.01)  # inconsistent, typically
    lower = np.r_[np.full(20, -np.inf), 0.0, 0.0]
    return h, -h @ target, lower, np.full(22, np.inf), nominal


def test_the_lifted_lmi_and_the_substituted_one_find_the_same_minimiser(monkeypatch):
    """solve_lmi tries the lifted problem (fast to build) and falls back on the substituted one
    when ipopt runs out of iterations (found on the Kinova torque-sensor fit at 12 Hz, prior 0)."""
    import sysid.estimation.consistency as cons

    for seed in range(3):
        h, g, lower, upper, nominal = _two_link_problem(seed)
        lifted = cons.solve_lmi(h, g, lower, upper, 2, nominal)
        with monkeypatch.context() as m:
            m.setattr(cons, "_solve_lifted", lambda *args: None)  # as when it does not converge
            substituted = cons.solve_lmi(h, g, lower, upper, 2, nominal)

        def objective(x):
            return 0.5 * x @ h @ x + g @ x

        # one convex objective over the same (non-convex in θ) feasible set: ipopt's tolerances
        # (1e-12, acceptable 1e-9) leave the two answers 1e-9-level apart in objective
        scale = max(1.0, abs(objective(substituted)))
        assert abs(objective(lifted) - objective(substituted)) <= 1e-7 * scale, seed
        for k in range(2):  # both strictly inside the cone
            assert np.linalg.eigvalsh(pseudo_inertia(lifted[10 * k:10 * k + 10]))[0] > 0
            assert np.linalg.eigvalsh(pseudo_inertia(substituted[10 * k:10 * k + 10]))[0] > 0
