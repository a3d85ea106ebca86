"""`sysid record --drives` and `sysid import --drives` from the command line: bad input is one line (exit 2),
a bus without drives is refused before anything moves, a stopped rehearsal exits 3, a trace imports."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("canopen")

from sysid.acquisition import sine_trajectory  # noqa: E402
from sysid.acquisition.canopen.trace import read_trace  # noqa: E402
from sysid.dataset import read_dataset  # noqa: E402
from sysid.model.trajectory_csv import write_trajectory  # noqa: E402
from tests.helpers import assert_one_line_error, run_cli  # noqa: E402


@pytest.fixture(scope="module")
def files(ever6, tmp_path_factory):
    out = tmp_path_factory.mktemp("cli")
    write_trajectory(out / "traj.csv", sine_trajectory(ever6, 3.0, rate=200.0))
    joints = "\n".join(f"  {j}: {{node_id: {k + 1}}}" for k, j in enumerate(ever6.joints))
    (out / "drives.yaml").write_text(f"bus: {{interface: virtual, channel: sysid-test-empty-bus}}\njoints:\n{joints}\n")
    (out / "bad.yaml").write_text("joints:\n  l_joint1: {node_id: 300}\n")
    return out


@pytest.mark.slow  # five CLI subprocesses (~8 s); the library refusals run in the default suite
def test_bad_drive_options_are_one_line_errors(files):
    base = ("record", "ever6", str(files / "traj.csv"), "-o", str(files / "x.mcap"))
    assert_one_line_error(run_cli(*base, "--rehearse"), "--rehearse, --inject and --can-log need --drives")
    assert_one_line_error(run_cli(*base, "--drives", str(files / "bad.yaml"), "--rehearse"), "node_id must be")
    assert_one_line_error(run_cli(*base, "--drives", str(files / "drives.yaml"), "--inject", "fault:l_joint1@1"),
                          "add --rehearse")
    assert_one_line_error(run_cli(*base, "--drives", str(files / "drives.yaml"), "--rehearse", "--inject",
                                  "fault:nope@1"), "'nope' is not a recorded joint")
    (files / "t.asc").write_text("date Mon Dec 21 19:14:20.469 2026\nbase hex  timestamps absolute\n")
    assert_one_line_error(run_cli("import", str(files / "t.asc"), "--robot", "ever6", "-o", str(files / "x.mcap")),
                          "a CAN trace is decoded with the drives file", "--drives")
    assert not (files / "x.mcap").exists()


@pytest.mark.slow  # a CLI subprocess waiting out an SDO timeout (~3 s)
def test_a_bus_where_no_drive_answers_is_refused_before_anything_moves(files):
    # the drives file's bus: python-can's virtual interface with nobody on it (the hardware code path)
    result = run_cli("record", "ever6", str(files / "traj.csv"), "-o", str(files / "x.mcap"), "--drives",
                     str(files / "drives.yaml"), "--can-log", str(files / "empty.asc"))
    assert_one_line_error(result, "drive l_joint1 (node 1): reading 0x1018:01 failed over SDO")
    assert not (files / "x.mcap").exists()
    frames = read_trace(files / "empty.asc")
    assert len(frames) >= 1 and set(frames.can_id.tolist()) == {0x601}  # SDO requests to node 1, and nothing else


@pytest.mark.slow  # a rehearsal in a subprocess: ~6 s
def test_a_stopped_rehearsal_exits_3_and_its_trace_imports(files, ever6):
    result = run_cli("record", "ever6", str(files / "traj.csv"), "-o", str(files / "r.mcap"), "--drives",
                     str(files / "drives.yaml"), "--rehearse", "--inject", "fault:r_joint1@1.0", "--can-log",
                     str(files / "r.blf"), "--json")
    assert result.returncode == 3, result.stderr
    summary = json.loads(result.stdout)
    assert summary["stop"].startswith("r_joint1: EMCY 0xFF00") and summary["can_log"].endswith("r.blf")
    imported = run_cli("import", str(files / "r.blf"), "--drives", str(files / "drives.yaml"), "--robot", "ever6",
                       "-o", str(files / "i.mcap"), "--json")
    assert imported.returncode == 0, imported.stderr
    a, b = read_dataset(files / "r.mcap"), read_dataset(files / "i.mcap")
    assert a.n_samples == b.n_samples == json.loads(imported.stdout)["n_samples"]
    for name in a.channels:
        assert np.abs(getattr(a, name) - getattr(b, name)).max() <= 1e-9, name
    # BLF stores whole nanoseconds and python-can's writer truncates: a stamp may come back 1 ns early (ASC and
    # candump, with microseconds, come back exact: tests/pipeline/test_record_drives.py)
    assert np.abs(a.t - b.t).max() <= 1e-9 + 1e-12
