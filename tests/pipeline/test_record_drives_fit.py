"""The rehearsal is the simulated recording seen through CANopen: fitted, it validates as well as `sysid record`."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("canopen")

from sysid.acquisition.canopen import cia402 as c  # noqa: E402
from sysid.dataset.can_frames import read_can_frames  # noqa: E402
from tests.helpers import run_cli  # noqa: E402

pytestmark = pytest.mark.slow  # an optimised design, two 24 s recordings, a rehearsal and two fits: ~2 min


def _ok(result):
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout) if result.stdout.strip().startswith("{") else None


def test_rehearsed_optimised_trajectory_fits_like_the_simulated_recording(ever6, tmp_path):
    _ok(run_cli("excite", "ever6", "--preset", "optimized", "-o", str(tmp_path / "opt.csv"), "--json"))
    _ok(run_cli("excite", "ever6", "--preset", "paper", "-o", str(tmp_path / "paper.csv"), "--json"))
    lines = ["bus: {interface: socketcan, channel: can0, bitrate: 1000000}", "sync_period_ms: 10", "joints:"]
    lines += [f"  {j}: {{node_id: {k + 1}}}" for k, j in enumerate(ever6.joints)]
    (tmp_path / "drives.yaml").write_text("\n".join(lines) + "\n")
    _ok(run_cli("record", "ever6", str(tmp_path / "paper.csv"), "--seed", "1", "-o", str(tmp_path / "val.mcap"), "-q"))
    _ok(run_cli("record", "ever6", str(tmp_path / "opt.csv"), "--seed", "0", "-o", str(tmp_path / "sim.mcap"), "-q"))
    rehearsal = _ok(run_cli("record", "ever6", str(tmp_path / "opt.csv"), "--seed", "0", "--drives",
                            str(tmp_path / "drives.yaml"), "--rehearse", "--rehearse-start", "trajectory", "-o",
                            str(tmp_path / "reh.mcap"), "--json"))
    assert rehearsal["completed"] and rehearsal["missed_sync"] == 0
    sync = read_can_frames(tmp_path / "reh.mcap")
    sync = sync.select(sync.can_id == c.SYNC_ID)
    assert len(sync) == rehearsal["sync_periods"] and (sync.cycle[1:] - sync.cycle[:-1] == 1).all()
    rmse = {}
    for name in ("sim", "reh"):
        fit = _ok(run_cli("fit", "ever6", str(tmp_path / f"{name}.mcap"), "--validate", str(tmp_path / "val.mcap"),
                          "-o", str(tmp_path / f"{name}.json"), "--json"))
        rmse[name] = fit["validation"][0]["rmse_total"]
    # the bar: the same validation RMSE within 1.02x either way (measured 0.08516 vs 0.08518 N·m); the
    # rehearsal adds the drives' interpolation and the PDO units (counts, milli-rpm, mA) to the same plant and noise
    assert 1 / 1.02 <= rmse["reh"] / rmse["sim"] <= 1.02, rmse
