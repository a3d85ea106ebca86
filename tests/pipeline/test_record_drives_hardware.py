"""The real-hardware code path (python-can interface from the drives file, python-canopen's notifier thread,
the wall clock) against emulated drives answering on their own thread, over python-can's virtual interface."""

from __future__ import annotations

import itertools
import time

import numpy as np
import pytest

canopen = pytest.importorskip("canopen")

from sysid.acquisition import sine_trajectory  # noqa: E402
from sysid.acquisition.canopen.cia402 import JointScale  # noqa: E402
from sysid.acquisition.canopen.emulator import EmulatedDrives  # noqa: E402
from sysid.acquisition.canopen.link import BusClock  # noqa: E402
from sysid.acquisition.simulate import SimSettings, make_plant  # noqa: E402
from sysid.dataset import read_dataset  # noqa: E402
from sysid.dataset.can_frames import read_can_frames  # noqa: E402
from sysid.pipeline.record_drives import record_drives  # noqa: E402
from tests.drives_helpers import drives_for  # noqa: E402

pytestmark = pytest.mark.slow  # a 2.5 s trajectory in wall time, with set-up: ~5 s

_CHANNEL = itertools.count()


class _WallNetwork(canopen.Network):
    """The drives' side: python-can stamps frames with the epoch; the emulator counts from its start."""

    def __init__(self, epoch: float) -> None:
        super().__init__()
        self.epoch = epoch
        self.clock = BusClock(1_000_000)  # the emulator's stamps: unused on a wall-clock bus

    def notify(self, can_id, data, timestamp):
        super().notify(can_id, data, timestamp - self.epoch)


def test_the_hardware_path_records_emulated_drives_in_real_time(ever6, tmp_path):
    channel = f"sysid-hardware-test-{next(_CHANNEL)}"
    # 50 ms periods: the emulated drives run their physics in python-canopen's receive thread when SYNC comes
    # (50 ticks), on a machine other sessions share; a real drive answers within a few hundred microseconds
    drives = drives_for(ever6, sync_period_ms=50, bus={"interface": "virtual", "channel": channel})
    traj = sine_trajectory(ever6, 2.5, rate=200.0)
    plant = make_plant(ever6, SimSettings(rate=20.0))
    network = _WallNetwork(time.time())
    network.connect(interface="virtual", channel=channel)
    try:
        emulated = EmulatedDrives(plant, drives, JointScale.of(drives.drives, ever6.motors), traj.q[0])
        emulated.attach(network)
        summary = record_drives(ever6, traj, drives, tmp_path / "hw.mcap", can_log=tmp_path / "hw.asc")
    finally:
        network.disconnect()
    assert not summary.rehearsal
    # on a shared machine the wall clock may slip: the run must either complete or stop for missed deadlines,
    # never for anything the drives did
    assert summary.completed or "SYNC" in summary.stop or "no PDO" in summary.stop, summary.stop
    assert [n.vendor for n in summary.nodes] == [0xFB] * 6  # identity read over SDO through the notifier
    ds = read_dataset(tmp_path / "hw.mcap")
    assert ds.n_samples > 40
    frames = read_can_frames(tmp_path / "hw.mcap")
    sync = frames.select(frames.can_id == 0x80)
    assert len(sync) >= ds.n_samples and (np.diff(sync.t) > 0).all()
    # the arm followed the reference through the real path's timing (50 ms periods, wall-clock sleeps; the
    # drives interpolate cubics between targets 50 ms apart)
    assert np.degrees(np.abs(ds.q - ds.q_ref)).max() < 1.0
