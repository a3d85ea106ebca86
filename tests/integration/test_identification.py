"""Issue 5's acceptance on the simulated robot: excite -> record -> fit -> validate.

ever6 with the paper's excitation and the default sensor noise:
* the validation torque RMSE is within 10 % of the noise floor (the torque noise of the
  simulated current sensor, N·K·sqrt(σ_I² + Δ²/12), from the recording's metadata);
* the base parameters' errors against the truth (in the recording's metadata) are consistent
  with their reported standard deviations (chi-square at 99 %, full covariance) — on a 1 kHz
  log. At the default 100 Hz the arm's acceleration at velocity reversals is faster than the
  samples resolve; that model error is coloured, and σ²(W_bᵀW_b)⁻¹, which assumes white
  residuals, is then optimistic (measured χ² ≈ 84–145 for 46 parameters). Even at 1 kHz a
  small bias of the same origin grows visible with longer logs (χ² 75.6 on 10 periods against
  ≈ 45 on the default 5): the reported std describe the noise, not model error. The RMSE bar
  holds at both rates.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import scipy.stats

from sysid.dataset import read_dataset
from sysid.estimation import FitOptions, FitSettings, identify
from sysid.model import load_robot
from sysid_cli.app import main

from tests.shared_runs import ever6_paper_run


@pytest.fixture(scope="module")
def recordings(tmp_path_factory, shared_root):
    """The paper preset with sysid excite's defaults (5 periods, 24 s), recorded at 100 Hz with noise
    seeds 0 and 1 (shared with tests/validation/test_scenarios.py) and at 1 kHz with seed 0."""
    folder = ever6_paper_run(shared_root, tmp_path_factory.mktemp("ident"))
    (folder / "params.json").unlink()  # the test below writes its own
    assert main(["record", "ever6", str(folder / "traj.csv"), "-o", str(folder / "train_1khz.mcap"), "-q",
                 "--seed", "0", "--rate", "1000"]) == 0
    return folder


def test_validation_rmse_reaches_the_noise_floor(recordings, capsys):
    out = recordings / "params.json"
    assert main(["fit", "ever6", str(recordings / "train.mcap"), "--validate", str(recordings / "val.mcap"),
                 "-o", str(out), "--json"]) == 0
    capsys.readouterr()
    params = json.loads(out.read_text())
    meta = read_dataset(recordings / "val.mcap").metadata
    floor = np.array(meta["torque_noise_floor_Nm"])
    floor_total = float(np.sqrt(np.mean(floor**2)))
    rmse = params["fit"]["validation"][0]["rmse_total"]
    print(f"validation RMSE {rmse:.4f} N·m, noise floor {floor_total:.4f} N·m (ratio {rmse / floor_total:.3f}); "
          f"paper's total RMSE on EveR6: 0.697")
    assert rmse < 1.10 * floor_total  # the bar: within 10 % of the floor
    assert rmse < 1.05 * floor_total  # issue 12's bar for the data-chosen defaults (measured 1.013)
    assert rmse > 0.95 * floor_total  # and not below it: the floor is the measurement noise itself
    per_joint = params["fit"]["validation"][0]["rmse_per_joint"]
    for joint, value in per_joint.items():
        assert value < 1.15 * floor[params["joints"].index(joint)], joint


def test_base_parameter_errors_match_their_std(recordings):
    robot = load_robot("ever6")
    result, _ = identify(robot, [recordings / "train_1khz.mcap"], [], FitSettings(options=FitOptions()))
    truth = read_dataset(recordings / "train_1khz.mcap").metadata["truth"]["parameters"]
    names = truth["names"]
    assert tuple(names) == result.regressor.names
    beta_true = result.base.E @ np.array(truth["values"])
    err = result.beta - beta_true
    # full covariance of the base estimate, the one the reported std are the diagonal of
    np.testing.assert_allclose(np.sqrt(np.diag(result.beta_cov)), result.beta_std, rtol=1e-12)
    stat = float(err @ np.linalg.solve(result.beta_cov, err))
    r = result.base.rank
    limit = scipy.stats.chi2.ppf(0.99, r)
    print(f"chi-square of the base-parameter errors {stat:.1f} for {r} parameters (99 % limit {limit:.1f}); "
          f"largest |error|/std {np.max(np.abs(err) / result.beta_std):.2f}")
    assert stat < limit


@pytest.mark.slow
def test_defaults_reach_the_noise_floor_at_1khz(recordings, capsys):
    """Issue 12: the data-chosen defaults (cut-off and prior by cross-validation) stay within
    1.05x the noise floor on a 1 kHz log too (measured 1.011, cut-off 30 Hz, prior 0.001)."""
    val = recordings / "val_1khz.mcap"
    if not val.exists():
        assert main(["record", "ever6", str(recordings / "traj.csv"), "-o", str(val), "-q", "--seed", "1",
                     "--rate", "1000"]) == 0
    out = recordings / "params_1khz.json"
    assert main(["fit", "ever6", str(recordings / "train_1khz.mcap"), "--validate", str(val), "-o", str(out),
                 "--json"]) == 0
    capsys.readouterr()
    params = json.loads(out.read_text())
    floor = np.array(read_dataset(val).metadata["torque_noise_floor_Nm"])
    rmse = params["fit"]["validation"][0]["rmse_total"]
    assert rmse < 1.05 * float(np.sqrt(np.mean(floor**2)))  # the bar for the defaults
