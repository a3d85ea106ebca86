"""Every injected stop of a rehearsal: each drive in quick stop within one SYNC period of the fault, read from
the CAN frames of the recording; exit 3; the recording up to the stop reads and fits."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("canopen")

from sysid.acquisition import sine_trajectory  # noqa: E402
from sysid.acquisition.canopen import cia402 as c  # noqa: E402
from sysid.dataset import read_dataset  # noqa: E402
from sysid.dataset.can_frames import read_can_frames  # noqa: E402
from sysid.model.trajectory_csv import write_trajectory  # noqa: E402
from tests.drives_helpers import controlwords, drives_for, statuswords  # noqa: E402
from tests.helpers import run_cli  # noqa: E402

pytestmark = pytest.mark.slow  # three rehearsals and three fits: ~30 s

PERIOD = 0.01
FAULT_AT = 2.0  # [s] of trajectory time


@pytest.fixture(scope="module")
def files(ever6, tmp_path_factory):
    out = tmp_path_factory.mktemp("stops")
    write_trajectory(out / "traj.csv", sine_trajectory(ever6, 4.0, rate=200.0))
    lines = ["bus: {interface: socketcan, channel: can0, bitrate: 1000000}", "sync_period_ms: 10",
             "heartbeat: {producer_ms: 100, consumer_ms: 250}", "max_missed_sync: 3", "joints:"]
    lines += [f"  {j}: {{node_id: {k + 1}}}" for k, j in enumerate(ever6.joints)]
    (out / "drives.yaml").write_text("\n".join(lines) + "\n")
    return out


def _rehearse(files, name: str, inject: str):
    result = run_cli("record", "ever6", str(files / "traj.csv"), "--drives", str(files / "drives.yaml"), "--rehearse",
                     "--inject", inject, "-o", str(files / f"{name}.mcap"), "--json")
    assert result.returncode == 3, result.stderr  # the command ran, wrote what it could, missed its goal
    summary = json.loads(result.stdout)
    assert summary["stop"] and not summary["completed"]
    assert "stopped:" in result.stderr and "Traceback" not in result.stderr
    return summary, read_can_frames(files / f"{name}.mcap")


def _quick_stops(frames, nodes) -> dict[int, float]:
    """First time each node was sent the quick-stop controlword."""
    first: dict[int, float] = {}
    for t, node, cw in controlwords(frames, nodes):
        if cw == c.CW_QUICK_STOP and node not in first:
            first[node] = t
    return first


def _reads_and_fits(files, name: str, stop_time: float) -> None:
    ds = read_dataset(files / f"{name}.mcap")
    assert ds.n_samples > 150 and np.isfinite(ds.tau).all()
    fit = run_cli("fit", "ever6", str(files / f"{name}.mcap"), "-o", str(files / f"{name}.json"), "--json")
    assert fit.returncode == 0, fit.stderr
    report = json.loads(fit.stdout)
    assert report["physically_consistent"]
    # the train RMSE of a clean rehearsal is the current noise, ~0.08 N·m on these joints; samples with a drive
    # unpowered (0 mA while the arm is held) or cut mid-period would push it well past 0.3
    assert 0.0 < report["rmse_total"] < 0.3, report["rmse_total"]
    assert ds.t[-1] < stop_time + 5.0  # the recording ends with the stop, not with the trajectory


def _first_status_after(frames, node: int, t: float) -> int:
    return next(sw for tt, n, sw in statuswords(frames, [node]) if n == node and tt > t)


def test_a_drive_fault_quick_stops_every_drive_within_one_period(files, ever6):
    summary, frames = _rehearse(files, "fault", f"fault:{ever6.joints[4]}@{FAULT_AT}")
    t_fault = summary["trajectory_start_s"] + FAULT_AT
    nodes = list(range(1, 7))
    qs = _quick_stops(frames, nodes)
    assert sorted(qs) == nodes
    # the master quick-stops every drive as the EMCY arrives (its receive callback), within ~1 ms of the fault
    assert all(t_fault < t <= t_fault + PERIOD for t in qs.values()), (t_fault, qs)
    emcy = [t for t, i in zip(frames.t, frames.can_id) if i == c.EMCY + 5]
    assert emcy and abs(emcy[0] - t_fault) <= 1e-3 + 1e-9  # the drive's EMCY at the fault (1 ms ticks)
    for node in nodes:  # the next TPDO: quick stop active, the faulty drive in fault
        sw = _first_status_after(frames, node, qs[node])
        assert (c.state_of(sw) == "fault") if node == 5 else c.is_quick_stop(sw), (node, hex(sw))
    _reads_and_fits(files, "fault", summary["stop_time_s"])


def test_a_lost_heartbeat_quick_stops_every_drive_within_one_period(files, ever6):
    summary, frames = _rehearse(files, "heartbeat", f"heartbeat-loss:{ever6.joints[0]}@{FAULT_AT}")
    beats = frames.t[frames.can_id == c.HEARTBEAT + 1]
    deadline = beats[-1] + 0.25  # the consumer time: the heartbeat counts as lost from here
    assert beats[-1] <= summary["trajectory_start_s"] + FAULT_AT
    qs = _quick_stops(frames, range(1, 7))
    # the master looks at heartbeats on each SYNC and counts one that expires before the next SYNC as lost:
    # the quick stops go out within one period of the consumer deadline (before it rather than after)
    assert len(qs) == 6 and all(abs(t - deadline) <= PERIOD for t in qs.values()), (deadline, qs)
    assert min(qs.values()) > beats[-1] + 0.25 - PERIOD  # never while the heartbeat could still come in time
    for node in range(1, 7):
        assert c.is_quick_stop(_first_status_after(frames, node, qs[node]))
    _reads_and_fits(files, "heartbeat", summary["stop_time_s"])


def test_missed_sync_deadlines_quick_stop_every_drive_within_one_period(files):
    summary, frames = _rehearse(files, "sync", f"drop-sync:5@{FAULT_AT}")
    sync = frames.select(frames.can_id == c.SYNC_ID)
    gap = int(np.argmax(np.diff(sync.t)))
    assert np.diff(sync.cycle)[gap] == 6  # five periods without SYNC, seen in the counter
    assert np.diff(sync.cycle).max() == 6 and (np.delete(np.diff(sync.cycle), gap) == 1).all()
    limit_reached = sync.t[gap] + 3 * PERIOD  # the third missed deadline: max_missed_sync
    # the drives watch SYNC: the first to see the third deadline pass quick-stops itself (EMCY 0x8100, 1 ms
    # ticks), the master quick-stops every drive on that EMCY; every drive stops one way or the other
    emcy = {int(i) - c.EMCY: t for t, i in zip(frames.t, frames.can_id) if c.EMCY < i <= c.EMCY + 6}
    first = min(emcy.values())
    assert limit_reached < first <= limit_reached + 1e-3 + 1e-9, (limit_reached, emcy)
    qs = _quick_stops(frames, range(1, 7))
    stopped = {n: min(t for t in (emcy.get(n), qs.get(n)) if t is not None) for n in range(1, 7)}
    assert all(limit_reached < t <= limit_reached + PERIOD for t in stopped.values()), (limit_reached, stopped)
    for node in range(1, 7):  # ... and each reports it at the first SYNC after the gap
        assert c.is_quick_stop(_first_status_after(frames, node, sync.t[gap + 1] - 1e-9))
    assert "missed 5 SYNC deadlines" in summary["stop"]
    _reads_and_fits(files, "sync", summary["stop_time_s"])


def test_ctrl_c_quick_stops_every_drive_in_the_next_period(ever6, tmp_path, monkeypatch):
    from sysid.acquisition import sine_trajectory
    from sysid.pipeline import drive_session
    from sysid.pipeline.record_drives import RehearsalOptions, record_drives

    check, seen = drive_session.Monitor.check, []

    def interrupted(self, t, moving):  # Ctrl-C while the master looks at period 150's replies
        seen.append(t)
        if len(seen) == 150:
            raise KeyboardInterrupt
        return check(self, t, moving)

    monkeypatch.setattr(drive_session.Monitor, "check", interrupted)
    summary = record_drives(ever6, sine_trajectory(ever6, 3.0, rate=200.0), drives_for(ever6), tmp_path / "c.mcap",
                            rehearse=RehearsalOptions(start="trajectory"))
    assert summary.stop == "interrupted (Ctrl-C)"
    frames = read_can_frames(tmp_path / "c.mcap")
    sync = frames.select(frames.can_id == c.SYNC_ID)
    assert (np.diff(sync.cycle) == 1).all() and len(np.unique(sync.cycle)) == len(sync)  # no SYNC number twice
    t_int = seen[149]
    next_sync = sync.t[np.searchsorted(sync.t, t_int + 1e-9)]
    qs = _quick_stops(frames, range(1, 7))
    assert len(qs) == 6 and all(next_sync < t < next_sync + PERIOD for t in qs.values()), (t_int, qs)
    assert read_dataset(tmp_path / "c.mcap").n_samples > 100  # kept, complete, readable


def test_a_following_error_and_a_current_beyond_its_limit_stop_the_run(ever6, tmp_path):
    from importlib.resources import files as data_files

    from sysid.acquisition import sine_trajectory
    from sysid.model import load_robot
    from sysid.pipeline.drive_envelope import check_envelope
    from sysid.pipeline.record_drives import RehearsalOptions, record_drives

    traj = sine_trajectory(ever6, 3.0, rate=200.0)
    joint = ever6.joints[3]
    tight = drives_for(ever6, joints={joint: {"following_error_deg": 0.005}})  # tighter than the loop tracks
    summary = record_drives(ever6, traj, tight, tmp_path / "fe.mcap", rehearse=RehearsalOptions(start="trajectory"))
    assert f"{joint}: following error beyond 0.005 deg" in summary.stop
    assert f"{joint}: EMCY 0x8611" in summary.stop  # the drive's own report (CiA 402 following error)

    # a current limit the nominal model clears by 2 %, on the joint whose true torque constant is the lowest of
    # a truth drawn 50 % off the motors file: the real drive needs far more current than predicted
    from sysid.acquisition.simulate import SimSettings, make_plant

    sim = SimSettings(true_gains=0.5)
    k = int(np.argmin(make_plant(ever6, sim).truth.gain_factor))
    peak = check_envelope(ever6, traj, drives_for(ever6)).peak_current
    text = (data_files("sysid_data") / "robots" / "ever6" / "motors.yaml").read_text()
    motors = tmp_path / "motors.yaml"
    motors.write_text(_with_limit(text, ever6.joints[k], 1.02 * peak[k]))
    tight_robot = load_robot("ever6", motors=motors)
    summary = record_drives(tight_robot, traj, drives_for(tight_robot), tmp_path / "cur.mcap",
                            rehearse=RehearsalOptions(sim, start="trajectory"))
    assert f"{ever6.joints[k]}: current" in summary.stop and "beyond its limit" in summary.stop, summary.stop
    assert read_dataset(tmp_path / "cur.mcap").n_samples > 10


def _with_limit(text: str, joint: str, limit: float) -> str:
    """The motors file with one joint's current limit replaced (its anchor entry copied, then overridden)."""
    import yaml

    data = yaml.safe_load(text)
    entry = dict(data["joints"][joint])
    entry["current_limit"] = float(limit)
    data["joints"][joint] = entry
    return yaml.safe_dump(data)
