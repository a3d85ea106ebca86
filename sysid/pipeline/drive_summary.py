"""What a drive recording says about itself: its summary (``--json``, the text lines) and its dataset metadata."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from sysid.acquisition.canopen.master import NodeInfo
from sysid.acquisition.metadata import metadata_header, sim_metadata
from sysid.dataset.can_frames import CAN_TOPIC
from sysid.pipeline.drive_envelope import Envelope

__all__ = ["DriveRecordSummary", "drive_metadata"]


@dataclass(frozen=True, eq=False)
class DriveRecordSummary:
    """What a drive recording produced.

    Attributes:
        path: the dataset written. joints: n names. rehearsal: emulated drives.
        n_samples: kept periods. periods: SYNC periods run. duration: trajectory time covered [s].
        wall_time: [s]. bus_time: bus time of the whole session [s].
        stop: why the run stopped early ("" when it completed).
        stop_time: trajectory time [s] of the stop (nan when none).
        missed_sync: SYNC deadlines missed in all.
        nodes: what each drive reported. envelope: the checked envelope.
        frames: CAN frames logged. can_log: trace written, or None.
        trajectory_start: dataset time [s] of the trajectory's first knot (nan if never reached).
    """

    path: Path
    joints: tuple[str, ...]
    rehearsal: bool
    n_samples: int
    periods: int
    duration: float
    wall_time: float
    bus_time: float
    stop: str
    stop_time: float
    missed_sync: int
    nodes: tuple[NodeInfo, ...]
    envelope: Envelope
    frames: int
    can_log: Path | None
    trajectory_start: float = math.nan

    @property
    def completed(self) -> bool:
        """True when the trajectory ran to its end without a stop."""
        return not self.stop

    @property
    def realtime_factor(self) -> float:
        """Bus seconds per wall-clock second."""
        return self.bus_time / self.wall_time if self.wall_time > 0 else math.inf

    def as_dict(self) -> dict:
        """JSON-friendly form (``--json``)."""
        return {"output": str(self.path), "source": "canopen-rehearsal" if self.rehearsal else "canopen",
                "joints": list(self.joints), "completed": self.completed, "stop": self.stop or None,
                "stop_time_s": None if math.isnan(self.stop_time) else self.stop_time,
                "n_samples": self.n_samples, "sync_periods": self.periods, "missed_sync": self.missed_sync,
                "duration_s": self.duration, "bus_time_s": self.bus_time, "wall_time_s": self.wall_time,
                "realtime_factor": self.realtime_factor, "can_frames": self.frames,
                "can_log": None if self.can_log is None else str(self.can_log),
                "trajectory_start_s": None if math.isnan(self.trajectory_start) else self.trajectory_start,
                "nodes": [n.as_dict() for n in self.nodes], "envelope": self.envelope.as_dict()}

    def text(self) -> str:
        """Human summary."""
        kind = "emulated drives" if self.rehearsal else "drives"
        lines = [f"wrote {self.path}: {self.n_samples} samples, {len(self.joints)} joints on {kind}, "
                 f"{self.periods} SYNC periods ({self.missed_sync} missed), {self.frames} CAN frames",
                 f"bus time {self.bus_time:.2f} s in {self.wall_time:.2f} s wall "
                 f"({self.realtime_factor:.1f}x real time)"]
        if self.can_log is not None:
            lines.append(f"CAN trace: {self.can_log}")
        if self.stop:
            lines.append(f"STOPPED at t = {self.stop_time:.3f} s: {self.stop}; every drive got a quick stop, the "
                         f"recording up to the stop is kept")
        return "\n".join(lines)


def drive_metadata(robot, trajectory, drives, nodes, plant, settings, envelope, ramp) -> dict:
    """The dataset metadata of a drive recording: the simulated recorder's for a rehearsal (the plant's truth
    and noise), the import header for real drives, plus a ``canopen`` block (bus, drives, nodes, envelope)."""
    if plant is not None:
        meta = sim_metadata(robot, plant, settings, trajectory)
        meta["backend"] = "sysid.acquisition.canopen (rehearsal: emulated drives)"
    else:
        meta = metadata_header(robot, "canopen", "sysid.acquisition.canopen", drives.rate, drives.sync_period)
        meta["trajectory"] = {"source": trajectory.source, "t0_s": float(trajectory.t[0]),
                              "duration_s": trajectory.duration, "knots": int(trajectory.t.size)}
    meta["canopen"] = {
        "bus": {"interface": "virtual" if plant is not None else drives.bus.interface,
                "channel": drives.bus.channel, "bitrate": drives.bus.bitrate},
        "sync_period_s": drives.sync_period, "heartbeat_producer_s": drives.heartbeat_producer,
        "heartbeat_consumer_s": drives.heartbeat_consumer, "max_missed_sync": drives.max_missed_sync,
        "drives": [{"joint": d.joint, "node_id": d.node_id, "counts_per_rev": d.counts_per_rev, "sign": d.sign,
                    "offset_rad": d.offset, "mode": d.mode, "current": d.current,
                    "following_error_rad": d.following_error} for d in drives.drives],
        "nodes": [n.as_dict() for n in nodes], "envelope": envelope.as_dict(),
        "ramp_s": ramp.duration, "can_topic": CAN_TOPIC,
        "reference": "the targets the drives interpolate (RPDO1 mirrored, one period of delay)",
    }
    meta["tau"] = "N*K*I (eq. 6) from the drives' current object (mA)"
    return meta
