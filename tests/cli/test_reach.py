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
        # 5 mm band: without compensation the arm sags ~1.3 mm, which the 1 mm default rightly calls unsettled
        rc, out, err = _reach(capsys, *TARGET, "--hold", "2", "--settle-mm", "5", "--json", *extra)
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
                        "--tmove", "1.5", "--hold", "1", "--start", "l_joint4=-45", "--settle-mm", "10")
    assert rc == 0
    assert out.startswith("reach vsa_torso: left arm to (0.200, 0.540, -0.050) m, gravity compensation: none")
    assert "final error" in out and "settling time" in out and "at 8 ms" in out


@pytest.mark.parametrize("args, fragment", [
    (TARGET[:1] + ["0.6", "0.1", "0.0"], "out of reach of the right arm"),
    (TARGET + ["--nominal-gravity", "--params", "p.json"], "exclude each other"),
    (TARGET + ["--params", "missing.json"], "params file not found"),
    (TARGET + ["--start", "r_joint4"], "JOINT=DEGREES"),
    (TARGET + ["--arm", "middle"], "'--arm': 'middle' is not one of 'right', 'left'"),
    (TARGET + ["--tmove", "0.2"], "use --tmove"),
])
def test_errors_are_one_line(capsys, tmp_path, args, fragment):
    args = [str(tmp_path / a) if a.endswith(".json") else a for a in args]
    rc, out, err = _reach(capsys, *args)
    assert rc == 2 and out == "" and len(err.strip().splitlines()) == 1 and fragment in err


def test_a_reach_that_never_settles_says_so_and_exits_3(capsys):
    """Issue 14: a reach that missed its goal exited 0 with no warning."""
    rc, out, err = _reach(capsys, *TARGET, "--hold", "2", "--json")
    summary = json.loads(out)
    assert rc == 3 and summary["goal_met"] is False and summary["settling_time_s"] is None
    assert err.startswith("sysid: error: reach missed its goal: never settled") and len(err.splitlines()) == 1


def test_a_joint_over_its_velocity_limit_is_a_failure():
    """Issue 14: 3.38 rad/s over a 3.00 rad/s limit passed silently; the verdict checks the true motion."""
    import dataclasses

    import numpy as np

    from sysid.pipeline.reach_run import ReachSpec, reach

    result = reach("vsa_torso", ReachSpec(arm="right", target=(0.2, 0.1, -0.05), hold_s=2.0,
                                          settle_tolerance_m=5e-3))
    assert result.failures() == []
    peak = float(np.abs(result.dq).max())
    slow = dataclasses.replace(result, velocity_limit=np.full(len(result.joints), 0.9 * peak))
    lines = slow.failures()
    assert lines and all("over its" in line for line in lines) and slow.summary()["goal_met"] is False


def test_error_contract_in_a_subprocess():
    result = run_cli("reach", "ever6", *TARGET)
    assert_one_line_error(result, "no DH arm tables")
