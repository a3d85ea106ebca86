"""`sysid reach`: JSON figures, the three compensations, and one-line errors."""

from __future__ import annotations

import json

import pytest

from sysid_cli.app import main

from tests.helpers import assert_one_line_error, run_cli
from tests.runtime.fitted import fit_true_torso

TARGET = ["--target", "0.2", "0.1", "-0.05"]  # negative coordinates pass as values of --target


@pytest.fixture(scope="module")
def params(tmp_path_factory):
    return fit_true_torso(tmp_path_factory.mktemp("reach_cli"))


def _reach(capsys, *args: str) -> tuple[int, str, str]:
    rc = main(["reach", "vsa_torso", *args])
    out, err = capsys.readouterr()
    return rc, out, err


def test_json_keys_and_the_three_compensations(capsys, params):
    figures = {}
    for label, extra in (("none", []), ("nominal", ["--nominal-gravity"]), ("identified", ["--params", str(params)])):
        rc, out, err = _reach(capsys, *TARGET, "--hold", "2", "--json", *extra)
        assert rc == 0 and err == ""
        summary = json.loads(out)
        for key in ("final_error_m", "settling_time_s", "peak_joint_velocity", "saturated"):
            assert key in summary
        assert summary["gravity"] == label and summary["arm"] == "right" and summary["target"] == [0.2, 0.1, -0.05]
        assert summary["control_period_s"] == 0.008 and summary["saturated"] is False
        figures[label] = summary
    with capsys.disabled():
        print("\n" + "\n".join(f"  {k:10s} final {1e3 * v['final_error_m']:.3f} mm, settling {v['settling_time_s']} s"
                               for k, v in figures.items()))
    assert figures["identified"]["final_error_m"] < figures["none"]["final_error_m"]
    assert figures["identified"]["params"] == str(params)


def test_left_arm_text_output(capsys):
    rc, out, _ = _reach(capsys, "--arm", "left", "--target", "0.2", "0.54", "-0.05", "--plan", "joint",
                        "--tmove", "1.5", "--hold", "1", "--start", "l_joint4=-45")
    assert rc == 0
    assert out.startswith("reach vsa_torso: left arm to (0.200, 0.540, -0.050) m, gravity compensation: none")
    assert "final error" in out and "settling time" in out and "at 8 ms" in out


@pytest.mark.parametrize("args, fragment", [
    (TARGET[:1] + ["0.6", "0.1", "0.0"], "out of reach of the right arm"),
    (TARGET + ["--nominal-gravity", "--params", "p.json"], "exclude each other"),
    (TARGET + ["--params", "missing.json"], "params file not found"),
    (TARGET + ["--start", "r_joint4"], "JOINT=DEGREES"),
    (TARGET + ["--arm", "middle"], "--arm right or --arm left"),
    (TARGET + ["--tmove", "0.2"], "longer --tmove"),
])
def test_errors_are_one_line(capsys, tmp_path, args, fragment):
    args = [str(tmp_path / a) if a.endswith(".json") else a for a in args]
    rc, out, err = _reach(capsys, *args)
    assert rc == 2 and out == "" and len(err.strip().splitlines()) == 1 and fragment in err


def test_error_contract_in_a_subprocess():
    result = run_cli("reach", "ever6", *TARGET)
    assert_one_line_error(result, "no DH arm tables")
