"""`sysid fit --check-only` (cli/fit_cmds.py, sysid/pipeline/fit_check.py): a check, not a fit."""

from __future__ import annotations

import json
import subprocess

import pytest

from sysid.dataset import write_dataset
from sysid.model import load_robot
from sysid.regressor import Regressor

from tests.helpers import assert_one_line_error, synthetic_dataset

#: The keys of the ``identifiability`` block (docs/stages/fit.md lists them).
BLOCK_KEYS = {"prior_weight", "reference_prior", "informed_threshold", "prior_decides_below", "collinear_r2_above",
              "n_base", "n_with_prior", "n_informed", "informed_share", "no_prior", "prior_decided", "friction",
              "friction_not_separable", "meaning"}


@pytest.fixture(scope="module")
def log(tmp_path_factory):
    folder = tmp_path_factory.mktemp("check")
    robot = load_robot("ever6")
    write_dataset(synthetic_dataset(robot, Regressor(robot).nominal(), seconds=12.0, seed=5), folder / "train.mcap")
    return folder


def test_check_only_prints_the_check_and_writes_nothing(log, capsys):
    from sysid_cli.app import main  # in this process: the console script `sysid` runs this main

    before = sorted(p.name for p in log.iterdir())
    code = main(["fit", "ever6", str(log / "train.mcap"), "--check-only", "-o", str(log / "params.json")])
    out = capsys.readouterr()
    result = subprocess.CompletedProcess([], code, out.out, out.err)
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith("check only (no fit, nothing written)")
    assert "identifiability (prior weight" in result.stdout and "directions the prior decides" in result.stdout
    assert "friction the data cannot separate: none" in result.stdout  # two-way multi-sine on every joint
    assert sorted(p.name for p in log.iterdir()) == before  # no params.json, no temporary file left
    assert "chosen by cross-validation" in result.stderr  # --prior auto: the prior the fit would choose


def test_check_only_json_is_the_documented_block(log, capsys):
    from sysid_cli.app import main

    assert main(["fit", "ever6", str(log / "train.mcap"), "--check-only", "--json", "--prior", "0.01",
                 "--cutoff", "10"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["check_only"] is True and summary["fitted"] is False and summary["written"] is None
    assert summary["prior_chosen_by"] == "given" and summary["cutoff_hz"] == 10.0
    block = summary["identifiability"]
    assert set(block) == BLOCK_KEYS
    assert block["prior_weight"] == 0.01 and block["n_base"] == 46 == len(block["informed_share"])
    assert all(0.0 <= v <= 1.0 for v in block["informed_share"].values())
    assert {f["joint"] for f in block["friction"]} == set(load_robot("ever6").joints)
    assert not (log / "params.json").exists()
    # the fit of the same options writes the same block into params.json (JSON numbers: exact)
    params = log.parent / f"{log.name}_params.json"
    assert main(["fit", "ever6", str(log / "train.mcap"), "-o", str(params), "--prior", "0.01", "--cutoff", "10",
                 "--json"]) == 0
    capsys.readouterr()
    assert json.loads(params.read_text())["fit"]["identifiability"] == block


def test_check_only_refuses_fit_options_and_missing_logs(log, tmp_path, capsys):
    from sysid_cli.app import main

    for argv, fragments in (([str(log / "train.mcap"), "--validate", str(log / "train.mcap")],
                             ("--check-only", "--validate", "drop")),
                            ([str(tmp_path / "none.mcap")], ("none.mcap", "not found"))):
        code = main(["fit", "ever6", *argv, "--check-only"])
        out = capsys.readouterr()
        assert_one_line_error(subprocess.CompletedProcess([], code, out.out, out.err), *fragments)
    assert list(tmp_path.iterdir()) == []
