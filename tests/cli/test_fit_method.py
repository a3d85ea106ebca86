"""``sysid fit --method``: a method that did not converge exits 3 with its params written; a log
without a controller is refused in one line (exit 2); --controller-gains belongs to the
closed-loop methods."""

from __future__ import annotations

import json

import pytest

from tests.helpers import assert_one_line_error, run_cli, run_main, synthetic_dataset
from tests.pipeline.closed_loop_data import record

FAST = ("--cutoff", "rate", "--prior", "0", "--quiet")


@pytest.mark.slow
def test_a_method_that_does_not_converge_exits_3_with_its_last_iterate(ever6, tmp_path):
    run = record(ever6, tmp_path / "run.mcap", seconds=6.0, encoder_counts=256, current_noise=0.05)
    out = tmp_path / "params.json"
    result = run_cli("fit", "ever6", str(run), "-o", str(out), "--method", "idim-iv", "--method-iterations", "1",
                     "--method-tolerance", "1e-6", *FAST[:-1])
    # one iteration from least squares on noisy states moves the torque by more than 1e-6 (0.66 % measured)
    assert result.returncode == 3, result.stderr
    assert "did not converge" in result.stderr.splitlines()[-1]
    method = json.loads(out.read_text())["fit"]["method"]
    assert method["name"] == "idim-iv" and method["converged"] is False and method["iterations"] == 1
    assert "NOT CONVERGED" in result.stdout


@pytest.mark.slow
def test_a_log_without_a_controller_is_refused_for_the_closed_loop_methods(ever6, tmp_path):
    from sysid.dataset import write_dataset
    from sysid.regressor import Regressor

    log = write_dataset(synthetic_dataset(ever6, Regressor(ever6).nominal(), seconds=6.0), tmp_path / "open.mcap")
    out = tmp_path / "params.json"
    result = run_cli("fit", "ever6", str(log), "-o", str(out), "--method", "didim", *FAST)
    assert_one_line_error(result, "states no controller", "--controller-gains")
    assert not out.exists()


def test_controller_gains_without_a_closed_loop_method_is_refused(ever6, tmp_path):
    result = run_main("fit", "ever6", str(tmp_path / "missing.mcap"), "-o", str(tmp_path / "p.json"),
                      "--controller-gains", "400,20")
    assert_one_line_error(result, "--controller-gains")
