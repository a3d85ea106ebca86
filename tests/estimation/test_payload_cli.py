"""``sysid record --payload`` refuses a bad load with one line (issue 18)."""

from __future__ import annotations

import pytest

from tests.helpers import assert_one_line_error, run_cli, run_main


def test_record_payload_on_unknown_link_is_one_line(tmp_path):
    traj = tmp_path / "t.csv"
    cols = [f"{j}.{c}" for j in ("l_joint1", "l_joint2", "l_joint4", "r_joint1", "r_joint2", "r_joint4")
            for c in ("q", "dq", "ddq")]
    traj.write_text("t," + ",".join(cols) + "\n" + "".join(f"{t}," + ",".join(["0"] * 18) + "\n" for t in (0, 1)))
    result = run_main("record", "ever6", str(traj), "-o", str(tmp_path / "r.mcap"), "--payload", "1@nope")
    assert_one_line_error(result, "--payload", "not a link")
    assert not (tmp_path / "r.mcap").exists() and not (tmp_path / "r.mcap.partial").exists()
    result = run_main("record", "ever6", str(traj), "-o", str(tmp_path / "r.mcap"), "--payload", "heavy")
    assert_one_line_error(result, "MASS@LINK")


def test_fit_payload_needs_params(tmp_path):
    result = run_main("fit", "ever6", str(tmp_path / "none.mcap"), "--payload", "l_link4", "-o",
                      str(tmp_path / "o.json"))
    assert_one_line_error(result, "--params")


@pytest.mark.slow
def test_excite_record_fit_export_a_payload(tmp_path):
    """The whole CLI flow: arm fit, payload excitation, loaded recording, payload fit, URDF with the load."""
    import json

    import pinocchio as pin

    def ok(*args):
        result = run_cli(*args)
        assert result.returncode == 0, result.stderr
        return result

    ok("excite", "ever6", "--preset", "random", "--periods", "3", "--seed", "1", "-o", str(tmp_path / "arm.csv"))
    ok("record", "ever6", str(tmp_path / "arm.csv"), "-o", str(tmp_path / "arm.mcap"), "-q")
    ok("fit", "ever6", str(tmp_path / "arm.mcap"), "-o", str(tmp_path / "arm.json"))
    ok("excite", "ever6", "--payload", "l_link4", "-o", str(tmp_path / "pay.csv"))
    ok("record", "ever6", str(tmp_path / "pay.csv"), "-o", str(tmp_path / "pay.mcap"), "-q", "--seed", "3",
       "--payload", "1.2@l_link4:0.02,-0.01,0.05")
    before = (tmp_path / "arm.json").read_bytes()
    out = ok("fit", "ever6", str(tmp_path / "pay.mcap"), "--payload", "l_link4", "--params", str(tmp_path / "arm.json"),
             "-o", str(tmp_path / "armp.json"), "--json")
    assert (tmp_path / "arm.json").read_bytes() == before  # the input is never modified
    payload = json.loads(out.stdout)["payload"]
    assert abs(payload["mass"] - 1.2) < 3 * payload["std"]["mass"]
    ok("export", str(tmp_path / "armp.json"), "--format", "urdf", "-o", str(tmp_path / "armp.urdf"))
    model = pin.buildModelFromUrdf(str(tmp_path / "armp.urdf"))
    params = json.loads((tmp_path / "armp.json").read_text())
    arm_mass = next(p["value"] for p in params["parameters"] if p["name"] == "l_link4.m")
    # pinocchio merges the fixed payload link into l_joint4's body: arm link + payload, to rounding
    assert abs(model.inertias[model.getJointId("l_joint4")].mass - (arm_mass + payload["mass"])) < 1e-9
