"""The friction-term table: every term's column, simulator force, symbolic twin, rules and export.

Adding a term to :data:`FRICTION_TERMS` is checked here without a new test: each test runs over
every entry of the table.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sysid.acquisition import PlantConfig, SensorModel, SimulatedRobot
from sysid.acquisition.truth import TrueRobot
from sysid.errors import InputError
from sysid.model.drives import FrictionSpec
from sysid.regressor import Regressor
from sysid.export.friction_export import export_values, not_exported
from sysid.regressor.friction import (FRICTION_TERMS, TERM_BY_NAME, FrictionLaw, FrictionModel, JointSamples,
                                      resolve_terms, term_options)
from sysid.runtime.dynamics import RigidBodyModel

FORCE_TERMS = [t.name for t in FRICTION_TERMS if not t.in_mass_matrix and t.name != "fo"]
_PERFECT = SensorModel(current_noise=0.0, current_resolution=0.0, encoder_counts=16384)


def _truth(robot, terms: tuple[str, ...], seed: int) -> TrueRobot:
    """The nominal robot with friction ``terms`` on every joint at seeded random values [SI]."""
    fm = FrictionModel.uniform(robot.joints, terms)
    reg = Regressor(robot, fm)
    phi = reg.nominal()
    rng = np.random.default_rng(seed)
    for name in fm.names:
        phi[reg.names.index(name)] = rng.uniform(0.2, 2.0)
    return TrueRobot(robot, phi, reg.names, offset=rng.uniform(-0.5, 0.5, robot.dof),
                     armature=np.array(robot.model.armature), friction=fm)


@pytest.fixture(scope="module")
def plants(ever6):
    """One simulated robot per force term (that term alone on every joint)."""
    return {name: SimulatedRobot(ever6, _truth(ever6, (name,), 7), PlantConfig(sensors=_PERFECT))
            for name in FORCE_TERMS}


@settings(max_examples=25, deadline=None, derandomize=True)
@given(st.lists(st.floats(-3.0, 3.0), min_size=6, max_size=6), st.lists(st.floats(-3.0, 3.0), min_size=6, max_size=6),
       st.sampled_from(FORCE_TERMS))
def test_column_times_value_is_the_simulated_force(plants, ever6, dq_list, q_list, name):
    """Regressor column × true value + offset == the simulator's friction force (all joints, any pose)."""
    plant = plants[name]
    dq, q = np.array(dq_list), np.array(q_list)
    reg = Regressor(ever6, plant.truth.friction)
    y = reg.matrix(q[None], dq[None], np.zeros((1, 6)))[0, :, reg.n_inertial:]
    phi = plant.truth.parameters[reg.n_inertial:]
    # the same function evaluated twice (column, then force): agreement to rounding, 1e-12 N·m
    np.testing.assert_allclose(y @ phi + plant.truth.offset, plant.friction(dq, q), rtol=0, atol=1e-12)


def test_symbolic_column_is_the_numeric_one(ever6):
    """The CasADi regressor (the compiled kernel's source) evaluates every term like numpy."""
    from sysid.regressor.symbolic import SymbolicRegressor

    every = tuple(t.name for t in FRICTION_TERMS)
    fm = FrictionModel(ever6.joints, tuple(every for _ in ever6.joints), exclusive=False)
    rng = np.random.default_rng(3)
    q, dq, ddq = rng.normal(size=(3, 5, 6)) * np.array([0.5, 0.3, 1.0])[:, None, None]
    num = Regressor(ever6, fm).matrix(q, dq, ddq)
    sym = SymbolicRegressor(ever6, fm).matrix(q, dq, ddq)
    # two evaluations of the same algebra (pinocchio vs CasADi SX): 1e-10, as test_symbolic's bar
    np.testing.assert_allclose(sym, num, atol=1e-10)


@pytest.mark.parametrize("name", FORCE_TERMS)
def test_force_slope_is_the_derivative(ever6, name):
    """force_slope (the excitation Jacobian) against central differences of value·column, and its bound."""
    term = TERM_BY_NAME[name]
    fm = FrictionModel.uniform(ever6.joints, (name,))
    law = fm.law({}, Regressor(ever6, fm).nominal_gravity)
    dq = np.linspace(-0.4, 0.4, 81) + 1e-3  # off zero: asymmetric terms have a kink there
    g = np.linspace(-1.0, 1.0, 81)[:, None] * law.gravity.bound()  # nominal gravity torques up to the bound
    h = 1e-6
    for i in range(ever6.dof):
        x = JointSamples(dq, 0.0, g[:, i])
        up, down = (term.column(np, JointSamples(dq + d, 0.0, g[:, i]), fm) for d in (h, -h))
        fd = (up - down) / (2 * h) * 1.7
        # central differences of smooth functions with h = 1e-6: truncation ~h²·f''' ≈ 1e-6 relative
        np.testing.assert_allclose(term.force_slope(1.7, x, fm), fd, rtol=1e-5, atol=1e-5)
        bound = term.slope(np.full(ever6.dof, 1.7), law)
        assert np.all(np.abs(term.force_slope(1.7, x, fm)) <= np.broadcast_to(bound, (ever6.dof,))[i] * (1 + 1e-12))


def test_gravity_bound_holds_and_the_load_term_chains_to_q(ever6):
    """|g_i(q)| <= NominalGravity.bound(); the excitation's d(fl·s(q̇)·|g(q)|)/dq = finite differences."""
    from sysid.excitation.limits import nominal_torque_partials

    reg = Regressor(ever6, FrictionModel.uniform(ever6.joints, ("fv", "fc", "fl")))
    rng = np.random.default_rng(8)
    q = rng.uniform(-np.pi, np.pi, (400, 6))
    bound, g = reg.nominal_gravity.bound(), np.abs(reg.nominal_gravity(q))
    assert np.all(g <= bound) and np.all(g.max(0) > 0.5 * bound)  # a bound, and not a loose one
    load = [reg.names.index(f"{j}.fl") for j in ever6.joints]
    phi = reg.nominal()
    assert np.all(phi[load] == 0.0)  # nominal 0 without a motors-file load_coulomb
    phi[load] = 0.3
    dq, ddq = rng.normal(size=(2, 3, 6))
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(Regressor, "nominal", lambda self: phi)
        tau, jq, _, _ = nominal_torque_partials(reg, q[:3], dq, ddq)
    np.testing.assert_allclose(tau, reg.torque(q[:3], dq, ddq, phi), atol=1e-10)
    h = 1e-6
    for j in range(6):
        step = np.eye(6)[j] * h
        fd = (reg.torque(q[:3] + step, dq, ddq, phi) - reg.torque(q[:3] - step, dq, ddq, phi)) / (2 * h)
        # central differences of RNEA + fl·s·|g| (smooth away from g = 0) with h = 1e-6: ~1e-7 N·m/rad
        np.testing.assert_allclose(jq[:, :, j], fd, atol=1e-5)


def test_runtime_model_applies_the_same_law(ever6):
    truth = _truth(ever6, ("fv", "fcp", "fcn", "fs", "fl"), 11)
    law = truth.friction_law()
    others = {t: v for t, v in law.values.items() if t not in ("fv", "fc", "fo")}
    rb = RigidBodyModel(ever6.joints, truth.model, truth.viscous, truth.coulomb, truth.offset,
                        law.coulomb_eps, "truth", others, law.stribeck_velocity, law.gravity)
    q, dq = np.random.default_rng(0).normal(size=(2, 40, 6))
    np.testing.assert_array_equal(rb.friction(dq, q), law.torque(dq, q=q))  # the same function: bit for bit
    with pytest.raises(InputError, match="positions"):
        rb.friction(dq)  # the load term without q: one clear error, not a silent zero


def test_table_rules_are_consistent():
    spec_keys = {f.name for f in dataclasses.fields(FrictionSpec)}
    for term in FRICTION_TERMS:
        assert term.motors_key is None or term.motors_key in spec_keys
        assert term.nominal_from is None or term.nominal_from in spec_keys
        assert set(term.excludes) <= set(TERM_BY_NAME)
        for mapping, allowed in ((term.urdf, {"damping", "friction"}), (term.mjcf, {"damping", "frictionloss",
                                                                                   "armature"})):
            assert mapping is None or mapping[0] in allowed
        # a term an engine format cannot hold fully says why
        partial = term.urdf is None or term.urdf[1] != 1.0 or term.mjcf is None or term.mjcf[1] != 1.0
        assert not partial or term.not_exported
    assert term_options()["asymmetric"] == ("fcp", "fcn")
    assert resolve_terms(["viscous", "stribeck"]) == ("fv", "fs")


def test_asymmetric_replaces_coulomb_and_offset(ever6):
    for clash in (("fc", "fcp", "fcn"), ("fo", "fcp", "fcn")):
        with pytest.raises(InputError, match="collinear"):
            FrictionModel.uniform(ever6.joints, clash)
    # the pair spans Coulomb exactly: with it the regressor stays full rank where Coulomb+asym would not
    reg = Regressor(ever6, FrictionModel.uniform(ever6.joints, ("fv", "fcp", "fcn")))
    base = {reg.names[i] for i in reg.base.base_index}
    assert reg.base.rank == Regressor(ever6).base.rank + 6  # fcp and fcn both identifiable (fc's one more)
    assert {f"{j}.{t}" for j in ever6.joints for t in ("fcp", "fcn")} <= base


def test_export_mapping_and_provenance():
    values = {"fv": 0.5, "fcp": 1.0, "fcn": 3.0, "fs": 0.2, "fo": -0.1, "fl": 0.04}
    assert export_values("urdf", values) == {"damping": 0.5, "friction": 2.0}
    assert export_values("mjcf", values) == {"damping": 0.5, "frictionloss": 2.0, "armature": 0.0}
    lines = not_exported("mjcf", {"j1": values})
    assert any(line.startswith("torque offset fo") for line in lines)
    assert any(line.startswith("Stribeck breakaway fs") for line in lines)
    assert any("mean of fcp and fcn" in line for line in lines)
    for target in ("urdf", "mjcf"):  # no element holds it: dropped, with the reason, in both formats
        assert any(line.startswith("load-dependent Coulomb fl") and "nominal gravity torque" in line
                   and "dropped" in line for line in not_exported(target, {"j1": values}))


def test_friction_law_rejects_unknown_terms():
    with pytest.raises(InputError, match="unknown term"):
        FrictionLaw({"stiction": np.ones(2)})
