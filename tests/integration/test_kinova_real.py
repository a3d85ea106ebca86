"""Real Kinova Gen3 logs (``shared/real/kinova_gen3``, README there): defaults fit them.

Slow: each fit cross-validates its cut-off and prior over the training files. The data are
located at ``<repo>/../shared/real`` (or ``$SYSID_REAL_DIR``); the test skips without them.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from tests.kinova import motors_yaml, real_dir
from tests.kinova_grid import cad_and_ols, defaults, setup

pytestmark = pytest.mark.skipif(real_dir() is None, reason="real Kinova logs not found: put shared/real beside the "
                                                           "repository or set SYSID_REAL_DIR")


@pytest.mark.slow
def test_shipped_inconsistent_urdf_fits_with_defaults(tmp_path):
    """The URDF as shipped (two links with inconsistent inertias) fits with exit 0 and says so."""
    from sysid_cli.app import main

    from tests.kinova import TRAIN_CURRENT, VALIDATE, write_datasets

    train = write_datasets(tmp_path, TRAIN_CURRENT[:1], "current")
    out = tmp_path / "params.json"
    code = main(["fit", str(real_dir() / "gen3_7dof.urdf"), "--motors", str(motors_yaml(tmp_path)),
                 *map(str, train), "--cutoff", "12", "--prior", "0.1", "-o", str(out), "--json"])
    assert code == 0
    params = json.loads(out.read_text())
    assert any(w.startswith("prior-inconsistent") and "shoulder_link" in w for w in params["fit"]["warnings"])
    assert any(w.startswith("data: one-way: joint_1") for w in params["fit"]["warnings"])


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["current", "sensor"])
def test_defaults_beat_cad_and_plain_least_squares(tmp_path, kind):
    robot, train, validate = setup(kind, tmp_path)
    err, result, extra = defaults(robot, train, validate)
    ref = cad_and_ols(robot, train, validate, extra["preprocessing"]["cutoff_hz"])
    ref20 = cad_and_ols(robot, train, validate, 20.0)
    print(f"{kind}: defaults {100 * err:.1f} %, CAD {100 * ref['cad']:.1f} %, OLS {100 * ref['ols']:.1f} % "
          f"(same cut-off), OLS at 20 Hz {100 * ref20['ols']:.1f} %")
    assert result.physically_consistent
    assert math.isfinite(err)
    # measured (docs/accuracy-speed.md, Kinova Gen3): current 30.1 % vs CAD 73 % and OLS 42-75 %; torque sensors
    # see the README; the bar is only the ordering, which any honest default must keep
    assert err < ref["cad"] and err < ref["ols"] and err < ref20["ols"]
    assert np.all(np.abs(result.phi) < 1e6 * np.maximum(np.abs(result.nominal), 1.0))


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["current", "sensor"])
def test_friction_auto_is_safe_on_one_way_logs(tmp_path, kind):
    """``--friction auto`` on the real logs (every joint moves one way in the training runs).

    Measured (docs/stages/fit.md, `python -m tests.kinova_friction`, entropic defaults): current default
    27.93 %, auto 28.36 %; sensor default and auto 14.87 %. Before one-way joints were denied the sets with two dry
    terms, auto chose asymmetric Coulomb on two sensor joints and the held-out error was 1e7.
    """
    from tests.kinova_friction import compare

    out = compare(kind, tmp_path)
    choice = out["auto"]["friction"]
    # every set with two dry terms (load-dependent Coulomb is one too: one-way, |g| keeps its sign)
    assert all(sets == ["viscous,coulomb,offset", "viscous,asymmetric", "viscous,coulomb,load"]
               for sets in choice["not_offered"].values())
    assert choice["not_offered"]  # the training runs are one-way: the rule is exercised
    # no blow-up: within 5 % (relative) of the default's held-out error
    assert out["auto"]["heldout_relative"] < 1.05 * out["default"]["heldout_relative"]


#: The best held-out relative error of the 120-fit option grid (``python -m tests.kinova_grid sensor|current``,
#: 2026-12-21: 5 cut-offs × 3 friction sets × 4 bounds × LMI or not, a fixed prior of 0), and the
#: factor of it the defaults must stay within (the torque-sensor logs: 1.25; current: 1.05).
GRID_BEST = {"sensor": (0.1237, 1.25), "current": (0.2742, 1.05)}


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["sensor", "current"])
def test_defaults_are_near_the_grid_best_without_seeing_the_validation_runs(tmp_path, kind):
    """The one-way training runs open the entropic gate: its cut-off and weight chosen on the training
    files alone (held-out files and time blocks) land within the factor of the grid's best.

    Measured 2026-12-22: sensor 13.51 % (8 Hz, weight 1, delay −10 ms), current 27.93 % (12 Hz, 0.1).
    """
    err, result, extra = defaults(*setup(kind, tmp_path))
    selection = extra["selection"]
    best, factor = GRID_BEST[kind]
    print(f"{kind}: defaults {100 * err:.2f} % (cut-off {selection['cutoff_hz']:g} Hz, entropic weight "
          f"{selection['prior']:g}) against {factor:g} × the grid's best {100 * best:.2f} %")
    assert selection["prior_metric"] == "entropic" and "one way" in selection["gate"]
    assert result.options.prior_metric == "entropic" and result.physically_consistent
    assert selection["fold_kind"] == "files and time blocks" and selection["scores_relative"]
    assert err <= factor * best
