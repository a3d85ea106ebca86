"""Payload identification on the simulated robots (sysid.estimation.payload, issue 18).

The arm is fitted on its own short run; the load (1.2 kg, off-centre, a sphere of 3 cm) is
then identified from a ~10 s wrist excitation with the arm held at that fit. The errors of
the least-squares load against the truth are tested with the full covariance (χ², 10
degrees of freedom) and those of the consistent (LMI) load per parameter within 3σ.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.stats

from sysid.acquisition.simulate import SimSettings, simulate
from sysid.errors import InputError
from sysid.estimation import dataset_normal_equations, default_bounds, fit_normal_equations
from sysid.estimation.payload import fit_payload
from sysid.excitation.design import design_excitation
from sysid.excitation.payload_excitation import design_payload_excitation, wrist_joints
from sysid.model import load_robot
from sysid.model.payload import Payload, parse_payload, payload_link
from sysid.regressor import Regressor
from sysid.signals import Preprocessing

LOAD_COM = np.array([0.02, -0.01, 0.05])  # m, in the link frame



def _setup(name: str):
    robot = load_robot(name)
    link = robot.link_names[robot.dof // 2 - 1]  # the last link of the first arm
    arm = design_excitation(robot, "random", periods=2, seed=1)
    sim = simulate(robot, arm.trajectory, SimSettings(seed=100))
    ds = sim.dataset
    reg = Regressor(robot)
    ne = dataset_normal_equations(reg, ds, Preprocessing.default_for(ds.dt), ds.dt)
    fit = fit_normal_equations(reg, ne, default_bounds(reg.names, reg.nominal(), 0.3))
    pay = design_payload_excitation(robot, link, candidates=4)
    return robot, link, reg, fit, pay.result.trajectory, pay


def _errors(robot, link, reg, fit, trajectory, seed: int):
    load = Payload(link, 1.2, LOAD_COM)
    sim = simulate(robot, trajectory, SimSettings(seed=seed, payload=load))
    ds = sim.dataset
    ne = dataset_normal_equations(reg, ds, Preprocessing.default_for(ds.dt), ds.dt)
    result = fit_payload(reg, ne, fit.phi, link, arm_cov=fit.beta_cov, arm_E=fit.base.E)
    err_ls = result.phi_ls - load.phi()
    chi2 = float(err_ls @ np.linalg.solve(result.cov, err_ls))
    z_lmi = (result.phi - load.phi()) / np.sqrt(np.diag(result.cov))
    return result, chi2, z_lmi


@pytest.fixture(scope="module", params=["ever6", "vsa_torso"])
def setup(request):
    return _setup(request.param)


def _check(setup, seeds):
    robot, link, reg, fit, trajectory, pay = setup
    assert pay.result.timing.duration < 10.5  # the short log
    total = 0.0
    for seed in seeds:
        result, chi2, z = _errors(robot, link, reg, fit, trajectory, seed)
        print(f"{robot.name} seed {seed}: mass {result.payload.mass:.4f} ± {result.std['mass']:.4f} kg (true 1.2), "
              f"COM {np.round(result.payload.com, 4)} ± {np.round(result.std['com'], 4)} m, chi2 {chi2:.2f} "
              f"(99 % of chi2(10): {scipy.stats.chi2.ppf(0.99, 10):.1f}), max |z| LMI {np.max(np.abs(z)):.2f}, "
              f"rank {result.rank}, cond {result.condition_number:.2f}")
        assert result.rank == 10 and result.consistent
        # LMI load: each of the ten parameters within 3 sigma of the truth
        assert np.max(np.abs(z)) < 3.0
        total += chi2
    # sum of the seeds' chi2 ~ chi2(10 k) when the reported covariance is right (99 % quantile); the
    # seeds share one arm fit, so this also bounds the arm error the covariance carries
    assert total < scipy.stats.chi2.ppf(0.99, 10 * len(seeds))
    return total


def test_payload_recovered_within_3_sigma(setup):
    _check(setup, seeds=[1])


@pytest.mark.slow
def test_payload_recovered_over_seeds(setup):
    _check(setup, seeds=[2, 3, 4, 5, 6])


def test_payload_spec_round_trip_and_link():
    load = parse_payload("1.5@l_link4:0.01,0.02,0.03")
    assert load.mass == 1.5 and np.allclose(load.com, [0.01, 0.02, 0.03])
    again = Payload.from_phi(load.link, load.phi())
    np.testing.assert_allclose(again.inertia, load.inertia, atol=1e-15)  # exact algebra, rounding only
    link = payload_link(load)
    np.testing.assert_allclose(link.principal_axes @ np.diag(link.principal_moments) @ link.principal_axes.T,
                               load.inertia, atol=1e-15)
    xml_link, xml_joint = link.urdf_elements()
    assert 'type="fixed"' in xml_joint and "l_link4" in xml_joint and "1.5" in xml_link
    for bad in ("1.0", "x@l", "1@", "1@l:0,0", "-1@l"):
        with pytest.raises(InputError):
            parse_payload(bad)


def test_wrist_joints_and_unknown_link():
    robot = load_robot("vsa_torso")
    assert wrist_joints(robot, "l_link4") == ("l_joint2", "l_joint3", "l_joint4")
    with pytest.raises(InputError, match="not a link"):
        wrist_joints(robot, "nope")
