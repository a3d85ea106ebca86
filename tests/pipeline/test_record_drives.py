"""A short rehearsal on emulated CiA 402 drives: SYNC continuity, the reference followed, trace round trips,
and the refusals that happen before any drive is enabled."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("canopen")
pytest.importorskip("can")

from sysid.acquisition import sine_trajectory  # noqa: E402
from sysid.acquisition.canopen import cia402 as c  # noqa: E402
from sysid.acquisition.canopen.trace import import_trace, read_trace  # noqa: E402
from sysid.dataset import read_dataset  # noqa: E402
from sysid.dataset.can_frames import read_can_frames  # noqa: E402
from sysid.errors import LimitViolationError  # noqa: E402
from sysid.model.trajectory import Trajectory  # noqa: E402
from sysid.pipeline.drive_session import TraceWriter  # noqa: E402
from sysid.pipeline.record_drives import RehearsalOptions, record_drives  # noqa: E402
from tests.drives_helpers import controlwords, drives_for  # noqa: E402


@pytest.fixture(scope="module")
def run(ever6, tmp_path_factory):
    """2.5 s of multi-sine on ever6's six default joints from its start (the ramp from home runs in the slow
    stop tests), ASC trace beside."""
    out = tmp_path_factory.mktemp("rehearsal")
    traj = sine_trajectory(ever6, 2.5, rate=200.0)
    drives = drives_for(ever6)
    summary = record_drives(ever6, traj, drives, out / "run.mcap", rehearse=RehearsalOptions(start="trajectory"),
                            can_log=out / "run.asc")
    return summary, traj, drives, out


def test_rehearsal_completes_with_a_continuous_sync_counter(run):
    summary, _, drives, out = run
    assert summary.completed and summary.missed_sync == 0
    frames = read_can_frames(out / "run.mcap")
    sync = frames.select(frames.can_id == c.SYNC_ID)
    assert len(sync) == summary.periods
    assert (np.diff(sync.cycle) == 1).all()  # every period has its SYNC, none twice
    assert (sync.data[:, 0] == sync.cycle % c.SYNC_OVERFLOW + 1).all()  # the CiA 301 counter byte, 1..240
    # SYNC goes out on the period grid of the bus clock (1e-9 s: float sums of exact microsecond bit times)
    assert np.allclose(np.diff(sync.t), drives.sync_period, atol=1e-9, rtol=0)


def test_every_period_of_the_run_is_a_sample_that_follows_its_reference(run):
    summary, traj, drives, out = run
    ds = read_dataset(out / "run.mcap")
    assert ds.n_samples == summary.n_samples
    assert np.allclose(np.diff(ds.t), drives.sync_period, atol=1e-9, rtol=0)  # no period lost
    # the position loop keeps within a few tenths of a degree of what it interpolates (5 Hz bandwidth drives,
    # ~1 rad/s peaks); 0.5 deg would flag a reference off by a period
    assert np.degrees(np.abs(ds.q - ds.q_ref)).max() < 0.5
    # the reference is the trajectory, shifted to where it starts in the dataset (targets exact to a count:
    # 2π/(16384·100) rad ≈ 3.8e-6 rad)
    inside = (ds.t >= summary.trajectory_start) & (ds.t <= summary.trajectory_start + traj.duration)
    q, _, _ = traj.sample(ds.t[inside] - summary.trajectory_start + traj.t[0])
    assert inside.sum() > 240
    assert np.abs(ds.q_ref[inside] - q).max() < 1e-5
    assert summary.nodes[0].vendor == 0xFB and len(summary.nodes) == 6


def test_asc_trace_imports_to_the_recording(run, ever6):
    _, _, drives, out = run
    ds = read_dataset(out / "run.mcap")
    imported = import_trace(out / "run.asc", ever6, drives, out / "asc.mcap").dataset
    for name in ("t", *ds.channels):
        assert np.abs(getattr(imported, name) - getattr(ds, name)).max() <= 1e-9, name  # the bar


def test_candump_log_of_the_recorded_frames_imports_to_the_recording(run, ever6):
    _, _, drives, out = run
    ds = read_dataset(out / "run.mcap")
    writer = TraceWriter.open(out / "run.log")
    writer.write(read_can_frames(out / "run.mcap"))
    writer.close()
    assert len(read_trace(out / "run.log")) == len(read_can_frames(out / "run.mcap"))
    imported = import_trace(out / "run.log", ever6, drives).dataset
    for name in ("t", *ds.channels):
        assert np.abs(getattr(imported, name) - getattr(ds, name)).max() <= 1e-9, name


def _fast(traj: Trajectory, factor: float) -> Trajectory:
    """The same path ``factor`` times faster."""
    return Trajectory(traj.t / factor, traj.q, traj.dq * factor, traj.ddq * factor**2, traj.joints, "fast.csv")


def test_a_trajectory_beyond_a_limit_is_refused_before_the_bus_is_opened(ever6, tmp_path):
    traj = _fast(sine_trajectory(ever6, 3.0, rate=200.0), 6.0)
    with pytest.raises(LimitViolationError, match="refused before enabling any drive"):
        record_drives(ever6, traj, drives_for(ever6), tmp_path / "run.mcap", rehearse=RehearsalOptions(),
                      can_log=tmp_path / "run.asc")
    assert not list(tmp_path.iterdir())  # no recording, no trace: nothing went on the bus


def test_a_trajectory_beyond_the_current_envelope_is_refused(ever6, tmp_path):
    from sysid.model import load_robot

    from importlib.resources import files

    motors = tmp_path / "weak.yaml"
    text = (files("sysid_data") / "robots" / "ever6" / "motors.yaml").read_text()
    motors.write_text(text.replace("current_limit: 8.18", "current_limit: 0.5"))
    weak = load_robot("ever6", motors=motors)
    traj = sine_trajectory(weak, 3.0, rate=200.0)
    with pytest.raises(LimitViolationError, match="refused before enabling any drive"):
        record_drives(weak, traj, drives_for(weak), tmp_path / "run.mcap", rehearse=RehearsalOptions())
    assert not (tmp_path / "run.mcap").exists()


def test_a_measured_pose_outside_the_range_is_refused_before_enable_operation(ever6, tmp_path):
    traj = sine_trajectory(ever6, 3.0, rate=200.0)
    pose = np.zeros(ever6.dof)
    pose[1] = ever6.limit_arrays()["upper"][1] + 0.2  # the arm rests 11 deg beyond a joint's range
    with pytest.raises(LimitViolationError, match="outside the joint range"):
        record_drives(ever6, traj, drives_for(ever6), tmp_path / "run.mcap",
                      rehearse=RehearsalOptions(start=tuple(pose)), can_log=tmp_path / "run.asc")
    frames = read_trace(tmp_path / "run.asc")
    assert len(frames) > 50  # identity, modes and mapping went over SDO
    assert not controlwords(frames, range(1, 7))  # no RPDO at all, so no "enable operation" (0x000F)
    assert not (tmp_path / "run.mcap").exists()
