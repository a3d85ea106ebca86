"""`sysid fit --prior-metric entropic` from the command line: consistent without the LMI step, the
export loads in MuJoCo, a bad metric is one line."""

from __future__ import annotations

import json

import pytest

from sysid.dataset import write_dataset
from sysid.model import load_robot
from sysid.regressor import Regressor

from tests.helpers import consistent_truth, run_cli, synthetic_dataset

#: three CLI subprocesses and a fit: ~20 s on 2 shared cores, beyond the default suite's budget
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def entropic_fit(tmp_path_factory):
    folder = tmp_path_factory.mktemp("entropic")
    robot = load_robot("ever6")
    write_dataset(synthetic_dataset(robot, consistent_truth(Regressor(robot), seed=41), seconds=12.0, seed=42),
                  folder / "train.mcap")
    out = folder / "params.json"
    # --consistency none: the consistency must come from the prior itself, not from the LMI step
    result = run_cli("fit", "ever6", str(folder / "train.mcap"), "-o", str(out), "--json", "--cutoff", "rate",
                     "--prior", "0.01", "--prior-metric", "entropic", "--consistency", "none")
    assert result.returncode == 0, result.stderr
    return folder, out, json.loads(result.stdout)


def test_the_entropic_fit_is_consistent_without_the_lmi_step(entropic_fit):
    _, out, summary = entropic_fit
    assert summary["physically_consistent"] is True
    params = json.loads(out.read_text())
    assert params["fit"]["solver"]["name"] == "entropic-newton"


def test_the_entropic_fit_exports_to_an_mjcf_mujoco_loads(entropic_fit):
    mujoco = pytest.importorskip("mujoco")
    folder, out, _ = entropic_fit
    mjcf = folder / "identified.xml"
    result = run_cli("export", str(out), "--format", "mjcf", "-o", str(mjcf))
    assert result.returncode == 0, result.stderr
    model = mujoco.MjModel.from_xml_path(str(mjcf))  # raises on a non-physical body
    assert model.njnt == load_robot("ever6").dof


def test_an_unknown_prior_metric_is_one_line(tmp_path):
    result = run_cli("fit", "ever6", str(tmp_path / "none.mcap"), "--prior-metric", "riemann")
    assert result.returncode == 2 and "Traceback" not in result.stderr and "riemann" in result.stderr


def test_prior_auto_chooses_the_entropic_cutoff_and_weight_by_cross_validation(entropic_fit, tmp_path):
    folder, _, _ = entropic_fit
    out = tmp_path / "auto.json"
    result = run_cli("fit", "ever6", str(folder / "train.mcap"), "-o", str(out), "--json", "--prior-metric",
                     "entropic")
    assert result.returncode == 0, result.stderr
    fit = json.loads(out.read_text())["fit"]
    selection = fit["selection"]
    # one training file: its time blocks are the folds; every (cut-off, weight) pair scored, the chosen one listed
    assert selection["prior_metric"] == "entropic" and selection["fold_kind"] == "time blocks"
    assert selection["folds"] >= 2 and selection["gate"] == "--prior-metric entropic"
    chosen = f"{selection['cutoff_hz']:g} Hz, prior {selection['prior']:g}"
    # the tie rule: the chosen pair within the tie tolerance (2e-3 relative) of the smallest score
    assert selection["scores_relative"][chosen] <= (1 + 2e-3) * min(v for v in selection["scores_relative"].values() if v)
    assert fit["prior"]["metric"] == "entropic" and fit["physically_consistent"] is True
