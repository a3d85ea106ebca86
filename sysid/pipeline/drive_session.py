"""What the master watches during a drive run, and the python-can trace it can write beside the recording.

:class:`Monitor` listens on the master's network (python-canopen subscriptions) to every
drive's TPDO1/TPDO2, EMCY and heartbeat, and after each SYNC says whether the run must stop:
an EMCY, a fault bit, a following error (statusword bit 13), a drive that left "operation
enabled" during motion, a heartbeat older than the consumer time by the next SYNC, a drive
silent for ``max_missed_sync`` periods, or a current beyond the motor's limit. An EMCY also
calls :attr:`Monitor.on_emcy` as it arrives, so the quick stop need not wait for the next SYNC.

:class:`TraceWriter` writes frames with python-can's writers (Vector ASC, BLF, candump log),
into ``NAME.partial`` renamed at the end.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from sysid.acquisition.canopen import cia402 as c
from sysid.acquisition.canopen.cia402 import JointScale
from sysid.dataset.can_frames import CanFrames
from sysid.errors import OutputPathError
from sysid.model.drives_yaml import DrivesSpec

__all__ = ["Monitor", "TraceWriter", "TRACE_SUFFIXES"]

#: Trace formats python-can reads and writes: suffix -> binary file.
TRACE_SUFFIXES: dict[str, bool] = {".asc": False, ".blf": True, ".log": False}


class Monitor:
    """Per-period state of every drive, from the frames the master receives.

    Args:
        network: the master's python-canopen network.
        drives: the drives file. scale: their units.
        current_limit: (n,) motor current limits [A].
    """

    def __init__(self, network, drives: DrivesSpec, scale: JointScale, current_limit: np.ndarray) -> None:
        self.drives = drives
        #: called on an EMCY as it arrives (the recorder quick-stops every drive there and then)
        self.on_emcy = lambda: None
        self.scale = scale
        self.joints = drives.joints
        n = self.n = len(drives.drives)
        self.current_limit = np.asarray(current_limit, dtype=float)
        self.sw = np.zeros(n, dtype=np.int64)
        self.pos = np.zeros(n, dtype=np.int64)
        self.vel = np.zeros(n, dtype=np.int64)
        self.ma = np.zeros(n, dtype=np.int64)
        self.tp1 = np.zeros(n, dtype=bool)
        self.tp2 = np.zeros(n, dtype=bool)
        self.silent = np.zeros(n, dtype=np.int64)
        self.last_heartbeat = np.full(n, math.inf)
        self.emcy: list[tuple[int, int]] = []
        for k, d in enumerate(drives.drives):
            network.subscribe(c.TPDO1 + d.node_id, self._tpdo1(k))
            network.subscribe(c.TPDO2 + d.node_id, self._tpdo2(k))
            network.subscribe(c.EMCY + d.node_id, self._emcy(k))
            network.subscribe(c.HEARTBEAT + d.node_id, self._heartbeat(k))

    def _tpdo1(self, k: int):
        def on(can_id: int, data: bytes, timestamp: float) -> None:
            self.sw[k], self.pos[k] = c.unpack_tpdo1(data)
            self.tp1[k] = True
        return on

    def _tpdo2(self, k: int):
        def on(can_id: int, data: bytes, timestamp: float) -> None:
            self.vel[k], self.ma[k] = c.unpack_tpdo2(data)
            self.tp2[k] = True
        return on

    def _emcy(self, k: int):
        def on(can_id: int, data: bytes, timestamp: float) -> None:
            code = int.from_bytes(bytes(data[:2]), "little")
            if code:  # 0x0000 is "error reset"
                self.emcy.append((k, code))
                self.on_emcy()
        return on

    def _heartbeat(self, k: int):
        def on(can_id: int, data: bytes, timestamp: float) -> None:
            self.last_heartbeat[k] = timestamp
        return on

    def started(self, t: float) -> None:
        """The drives were started at bus time t: their heartbeat timers run from here."""
        self.last_heartbeat[:] = np.where(np.isfinite(self.last_heartbeat), self.last_heartbeat, t)

    def begin_cycle(self) -> None:
        """A new SYNC: forget the previous period's PDOs."""
        self.tp1[:] = False
        self.tp2[:] = False

    def complete(self) -> bool:
        """Every drive's TPDOs of this period arrived."""
        return bool(self.tp1.all() and self.tp2.all())

    def check(self, t: float, moving: bool) -> str:
        """Why the run must stop now ("" to go on).

        Args:
            t: bus time of this period's SYNC [s].
            moving: the drives should be in "operation enabled".
        """
        why = []
        for k, code in self.emcy:
            why.append(f"{self.joints[k]}: EMCY 0x{code:04X}")
        self.emcy = []
        answered = self.tp1 & self.tp2
        self.silent = np.where(answered, 0, self.silent + 1)
        for k in range(self.n):
            joint, sw = self.joints[k], int(self.sw[k])
            if answered[k] and sw & c.SW_FAULT:
                why.append(f"{joint}: fault (statusword 0x{sw:04X})")
            if answered[k] and sw & c.SW_FOLLOWING_ERROR:
                window = math.degrees(self.drives.drives[k].following_error)
                why.append(f"{joint}: following error beyond {window:g} deg")
            if moving and answered[k] and not sw & c.SW_FAULT and not c.is_enabled(sw):
                why.append(f"{joint}: left operation enabled ({c.state_of(sw)})")
            # a heartbeat that expires before the next SYNC counts as lost now: the quick stop then goes out
            # within one period of the consumer time, never a period after it
            age = t - self.last_heartbeat[k]
            if age + self.drives.sync_period > self.drives.heartbeat_consumer:
                why.append(f"{joint}: heartbeat lost ({1e3 * age:.0f} ms since the last by this SYNC, "
                           f"{1e3 * (age + self.drives.sync_period):.0f} ms by the next; limit "
                           f"{1e3 * self.drives.heartbeat_consumer:g} ms)")
            if self.silent[k] >= self.drives.max_missed_sync:
                why.append(f"{joint}: no PDO for {self.silent[k]} SYNC periods")
        current = np.abs(self.scale.current(self.ma))
        for k in np.flatnonzero(answered & (current > self.current_limit)):
            why.append(f"{self.joints[k]}: current {current[k]:.3f} A beyond its limit {self.current_limit[k]:.3f} A")
        return _grouped(why)

    def all_in(self, state: str) -> bool:
        """Every drive reported ``state`` in this period."""
        return bool(self.complete() and all(c.state_of(s) == state for s in self.sw))

    def states(self) -> str:
        """``joint: state`` of every drive."""
        return ", ".join(f"{j}: {c.state_of(s)}" for j, s in zip(self.joints, self.sw))

    def at_rest(self) -> bool:
        """Every answering drive is out of "operation enabled" and slower than 0.1 deg/s."""
        dq = np.abs(self.scale.dq(self.vel))
        return bool(all(not c.is_enabled(s) for s in self.sw) and (dq < math.radians(0.1)).all())


def _grouped(reasons: list[str]) -> str:
    """``joint: what`` reasons with one ``what`` for many joints said once: ``what (j1, j2)``."""
    by: dict[str, list[str]] = {}
    for r in reasons:
        joint, _, what = r.partition(": ")
        by.setdefault(what, []).append(joint)
    return "; ".join(f"{what} ({', '.join(joints)})" if len(joints) > 1 else f"{joints[0]}: {what}"
                     for what, joints in by.items())


class TraceWriter:
    """A python-can trace of the frames (``.asc``, ``.blf``, ``.log`` by suffix), renamed into place at the end."""

    def __init__(self, path: Path, writer, tmp: Path) -> None:
        self.path, self._writer, self._tmp = path, writer, tmp

    @classmethod
    def open(cls, path: str | os.PathLike[str]) -> TraceWriter:
        """Open ``path`` for writing.

        Raises:
            OutputPathError: an unknown suffix or a missing directory.
        """
        import can

        path = Path(path)
        if path.suffix not in TRACE_SUFFIXES:
            raise OutputPathError(f"--can-log {path}: expected a .asc, .blf or .log (candump) file; rename it")
        if not path.parent.is_dir():
            raise OutputPathError(f"--can-log {path}: directory {path.parent} does not exist; create it first")
        tmp = path.with_name(f".{path.name}.partial")
        kind = {".asc": can.ASCWriter, ".blf": can.BLFWriter, ".log": can.CanutilsLogWriter}[path.suffix]
        writer = kind(tmp, channel=0) if path.suffix == ".asc" else kind(tmp)
        return cls(path, writer, tmp)

    def write(self, frames: CanFrames) -> None:
        """Append frames (bus time)."""
        import can

        for k in range(len(frames)):
            self._writer.on_message_received(can.Message(
                timestamp=float(frames.t[k]), arbitration_id=int(frames.can_id[k]), is_extended_id=False,
                data=frames.payload(k), is_rx=not bool(frames.tx[k]), channel=0))

    def close(self) -> None:
        """Finish the trace and move it into place."""
        self._writer.stop()
        os.replace(self._tmp, self.path)
