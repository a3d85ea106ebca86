"""The paper preset is eq. 8–10 with Tables 1–2, between rest windows (sysid.excitation.fourier, presets)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sysid.errors import InputError
from sysid.excitation import FourierSeries, design_excitation, paper_series, write_excitation
from sysid.model.trajectory_csv import read_trajectory

# Tables 1-2 of the EveR6 paper, typed in again here (not imported) so the test is independent.
OMEGA_F = 1.57  # rad/s
A_DEG = [15, -10, 15, 15, -10]  # deg/s (unit argued in sysid.excitation.fourier)
B_DEG = [15, -10, 15, 15, -10]
Q0_DEG = {"1": 10.0, "2": 40.0, "4": 40.0}


def eq_8_to_10(tau: np.ndarray, q0_deg: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eq. 8, 9, 10 term by term, converted to SI (rad, rad/s, rad/s²)."""
    q = np.full_like(tau, math.radians(q0_deg))
    dq = np.zeros_like(tau)
    ddq = np.zeros_like(tau)
    for harmonic, (a, b) in enumerate(zip(A_DEG, B_DEG), start=1):
        a, b = math.radians(a), math.radians(b)
        w = OMEGA_F * harmonic
        q += a / w * np.sin(w * tau) - b / w * np.cos(w * tau)
        dq += a * np.cos(w * tau) + b * np.sin(w * tau)
        ddq += w * (b * np.cos(w * tau) - a * np.sin(w * tau))
    return q, dq, ddq


def test_paper_preset_equals_eq_8_to_10_away_from_the_windows(ever6, tmp_path):
    result = design_excitation(ever6, "paper", periods=3)
    traj, timing = result.trajectory, result.timing
    assert result.limits.ok
    inside = (traj.t >= timing.series_offset) & (traj.t <= timing.series_end)
    assert inside.sum() > 0.9 * 3 * timing.period * timing.rate  # the unwindowed periods are there
    write_excitation(result, tmp_path / "traj.csv")
    from_file = read_trajectory(tmp_path / "traj.csv")
    for source in (traj, from_file):
        tau = source.t[inside] - timing.series_offset
        for i, joint in enumerate(source.joints):
            q, dq, ddq = eq_8_to_10(tau, Q0_DEG[joint[-1]])
            # 1e-9 in SI is the bar; the values agree to round-off (~1e-15) in memory, and
            # the CSV keeps 17 significant digits, so the file agrees as closely
            np.testing.assert_allclose(source.q[inside, i], q, rtol=0, atol=1e-9)
            np.testing.assert_allclose(source.dq[inside, i], dq, rtol=0, atol=1e-9)
            np.testing.assert_allclose(source.ddq[inside, i], ddq, rtol=0, atol=1e-9)


def test_paper_preset_on_both_arms_and_the_unit_choice(ever6):
    series = paper_series(ever6)
    assert ever6.joints == ("l_joint1", "l_joint2", "l_joint4", "r_joint1", "r_joint2", "r_joint4")
    np.testing.assert_allclose(np.degrees(series.q0), [10, 40, 40, 10, 40, 40], atol=1e-12)  # exact up to round-off
    # deg/s reading: the swing bound sum_l |c_l|/(w l) with |c_l| = sqrt(a_l^2 + b_l^2) is ±27.7 deg
    bound = sum(math.hypot(a, b) / (OMEGA_F * k) for k, (a, b) in enumerate(zip(A_DEG, B_DEG), start=1))
    assert bound == pytest.approx(27.7, abs=0.05)
    q, _, _ = series.evaluate(np.linspace(0, series.period, 2001))
    swing = np.degrees(np.abs(q - series.q0).max(axis=0))
    assert np.all(swing <= bound + 1e-9) and np.all(swing > 15)  # a real swing, inside the bound
    # Table 1 ranges (-30..80, 0..110 deg) hold the whole swing about the offsets
    lim = ever6.limit_arrays()
    assert np.all(series.q0 - np.radians(bound) > lim["lower"]) and np.all(series.q0 + np.radians(bound) < lim["upper"])


def test_paper_preset_is_refused_where_the_paper_defines_none(vsa_torso, ever6):
    with pytest.raises(InputError, match="preset 'paper' is defined for ever6 only.*'vsa_torso'") as info:
        paper_series(vsa_torso)
    assert "\n" not in str(info.value) and "--preset optimized" in str(info.value)
    with pytest.raises(InputError, match="r_joint3"):
        paper_series(ever6.select(["r_joint1", "r_joint3"]))
    with pytest.raises(InputError, match="fixes --harmonics"):
        design_excitation(ever6, "paper", harmonics=4)
    with pytest.raises(InputError, match="unknown preset"):
        design_excitation(ever6, "best")


def test_series_validation_and_vector_round_trip():
    s = FourierSeries(2.0, np.ones((2, 3)), -np.ones((2, 3)), np.array([0.1, 0.2]))
    again = FourierSeries.from_vector(2.0, s.vector())
    np.testing.assert_array_equal(again.a, s.a)
    np.testing.assert_array_equal(again.q0, s.q0)
    assert s.period == pytest.approx(math.pi)
    with pytest.raises(InputError, match="omega_f"):
        FourierSeries(0.0, np.ones((2, 3)), np.ones((2, 3)), np.zeros(2))
    with pytest.raises(InputError, match="q0 must have shape"):
        FourierSeries(1.0, np.ones((2, 3)), np.ones((2, 3)), np.zeros(3))
    with pytest.raises(InputError, match="finite"):
        FourierSeries(1.0, np.full((1, 1), np.nan), np.ones((1, 1)), np.zeros(1))
    assert not s.a.flags.writeable  # frozen dataclass holds read-only arrays


def test_default_preset_is_the_registrys_paper_else_optimized(vsa_torso, ever6, tmp_path):
    from sysid.excitation.presets import default_preset
    from sysid.model import load_robot

    from tests.collision.mesh_checks import mesh_urdf

    assert default_preset(ever6) == "paper"  # its registry entry lists the paper's Tables 1-2
    assert default_preset(vsa_torso) == "optimized"  # registered, but with no paper preset
    assert default_preset(ever6.select(["r_joint1", "r_joint3"])) == "optimized"  # r_joint3 plays no paper joint
    arm = load_robot(str(mesh_urdf(tmp_path / "arm.urdf", "hand.stl")))
    assert default_preset(arm) == "optimized"  # any URDF
