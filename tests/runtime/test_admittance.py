"""Variable admittance, eq. 17-24 (sysid.runtime.admittance) and the push-sign pin."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from sysid.errors import InputError
from sysid.runtime.admittance import AdmittanceJoint, VariableAdmittance, damping_ratio_check, switching_coefficient
from sysid.runtime.presets import PRESETS, preset


def test_switching_coefficient_eq20_in_degrees():
    up, lo, beta = np.array([100.0]), np.array([30.0]), np.array([3.5])
    inside = switching_coefficient(np.array([60.0]), np.array([1.0]), up, lo, beta)
    assert inside[0] == pytest.approx(1.0 + 3.5 ** (60 - 100))  # ≈ 1 inside the range
    past = switching_coefficient(np.array([102.0]), np.array([1.0]), up, lo, beta)
    assert past[0] == pytest.approx(1.0 + 3.5**2)  # 2° past θ_u pushing up: α = 13.25
    down = switching_coefficient(np.array([102.0]), np.array([-1.0]), up, lo, beta)
    assert down[0] == pytest.approx(1.0 + 3.5 ** (-(102 - 30)))  # pushing back down is free
    capped = switching_coefficient(np.array([1000.0]), np.array([1.0]), up, lo, beta)
    assert np.isfinite(capped[0])


def test_push_moves_the_command_along_the_push():
    joint = AdmittanceJoint("j", mass=0.05, b_slow=2.0, b_fast=0.5, theta0_deg=50.0)
    adm = VariableAdmittance((joint,), 0.01)
    for _ in range(50):
        theta, dtheta, _ = adm.step(np.array([1.0]))  # τ̂_ext > 0: a push in +q (DESIGN.md sign)
    assert theta[0] > math.radians(50.0) and dtheta[0] > 0
    adm.reset(np.radians([50.0]))
    for _ in range(50):
        theta, _, _ = adm.step(np.array([-1.0]))
    assert theta[0] < math.radians(50.0)


def test_damping_ratio_check_eq24():
    ok = [j for name in PRESETS for j in preset(name).values()]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert damping_ratio_check(ok) == []  # the paper's presets are critically or over-damped
    bad = AdmittanceJoint("j", mass=0.05, b_slow=0.2, b_fast=0.1, k_active=50.0)
    with pytest.warns(UserWarning, match="damping ratio"):
        problems = damping_ratio_check([bad])
    assert len(problems) == 2  # B_s and B_f both under-damped


def test_parameter_switches_never_jump_the_command():
    """A switch of B_v (τ crossing τ_max) or K_v (τ changing sign) at tick k changes θ_m(k+1) by at
    most h²·Δτ/M: the switch acts on the acceleration, never on the position directly."""
    joint = preset("handshake")["joint4"]
    h = 0.01
    rng = np.random.default_rng(0)
    taus = rng.uniform(-0.5, 0.5, 100)
    for k, jump in ((40, 4.0), (60, -3.0)):
        a = VariableAdmittance((joint,), h)
        b = VariableAdmittance((joint,), h)
        for i, tau in enumerate(taus):
            ta = a.step(np.array([tau]))[0]
            tb = b.step(np.array([tau + (jump if i == k else 0.0)]))[0]
            if i == k:
                assert abs(tb[0] - ta[0]) <= h * h * abs(jump) / joint.mass + 1e-15
                assert a.last["K"][0] != b.last["K"][0] or a.last["B"][0] != b.last["B"][0]  # a switch happened
                break


def test_variable_reference_eq22_in_degrees_per_newton_metre_second():
    joint = AdmittanceJoint("j", mass=0.05, b_slow=2.0, b_fast=1.0, k_active=5.0, gamma_deg=5.0, theta0_deg=10.0)
    adm = VariableAdmittance((joint,), 0.01)
    for _ in range(100):
        adm.step(np.array([1.0]))
    assert math.degrees(adm.reference()[0]) == pytest.approx(10.0 + 5.0 * 1.0 * 1.0)  # 1 N·m for 1 s: +5°


def test_bad_parameters():
    with pytest.raises(InputError, match="B_s >= B_f"):
        AdmittanceJoint("j", mass=0.05, b_slow=0.5, b_fast=2.0)
    with pytest.raises(InputError, match="unknown admittance preset"):
        preset("tango")


def test_intent_filter_and_hysteresis_stop_stiffness_chatter():
    """eq. 21 on the raw sign toggles K every period when τ̂ is noise around zero; the intent
    low-pass with hysteresis switches only for a sustained opposing push."""
    rng = np.random.default_rng(1)
    noise = 0.1 * rng.standard_normal(400)  # N·m, the observer's noise with nobody pushing
    push = np.concatenate([noise[:200], noise[200:] - 1.5])  # then a real push against θ̃
    paper = preset("handshake")["joint4"]
    counts = {}
    for label, joint in (("paper", replace_joint(paper, intent_s=0.0, switch_torque=0.0)), ("sysid", paper)):
        adm = VariableAdmittance((joint,), 0.01)
        adm.reset(np.radians([40.0]))  # 20° below θ_0 = 60°: θ̃ > 0
        modes = []
        for tau in push:
            adm.step(np.array([tau]), theta0=np.radians([60.0]))
            modes.append(bool(adm.compliant[0]))
        counts[label] = int(np.sum(np.diff(modes) != 0))
        final_k = adm.last["K"][0]
    print(f"stiffness mode switches over 4 s: paper's sign rule {counts['paper']}, sysid {counts['sysid']}")
    assert counts["paper"] > 40 and counts["sysid"] <= 2
    assert modes[-1]  # the sustained opposing push did select compliance ...
    # ... and the stiffness moved there smoothly: 2 s of push is 20 time constants of 0.1 s
    assert abs(final_k - joint.k_compliant) < 1e-6 * joint.k_active


def replace_joint(joint, **changes):
    from dataclasses import replace

    return replace(joint, **changes)
