"""``sysid record --payload`` refuses a bad load with one line (issue 18)."""

from __future__ import annotations

from tests.helpers import assert_one_line_error, run_cli


def test_record_payload_on_unknown_link_is_one_line(tmp_path):
    traj = tmp_path / "t.csv"
    cols = [f"{j}.{c}" for j in ("l_joint1", "l_joint2", "l_joint4", "r_joint1", "r_joint2", "r_joint4")
            for c in ("q", "dq", "ddq")]
    traj.write_text("t," + ",".join(cols) + "\n" + "".join(f"{t}," + ",".join(["0"] * 18) + "\n" for t in (0, 1)))
    result = run_cli("record", "ever6", str(traj), "-o", str(tmp_path / "r.mcap"), "--payload", "1@nope")
    assert_one_line_error(result, "--payload", "not a link")
    assert not (tmp_path / "r.mcap").exists() and not (tmp_path / "r.mcap.partial").exists()
    result = run_cli("record", "ever6", str(traj), "-o", str(tmp_path / "r.mcap"), "--payload", "heavy")
    assert_one_line_error(result, "MASS@LINK")
