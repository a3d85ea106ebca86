"""The master's connection to the bus: a python-canopen network, its clock, and the frame log.

Two links share one interface, so the recorder runs the same code on both:

- :class:`RehearsalLink`: the master and the emulated drives (:mod:`.emulator`) each open
  python-can's ``virtual`` interface on one private channel. Everything runs in the calling
  thread on the bus's own clock: every frame is stamped with bus time and advances it by its
  transmission time at the bus bitrate, and after each send both sides' receive queues are
  drained into their networks (so an SDO request is answered before ``upload`` returns). No
  wall-clock sleeps: it runs as fast as the CPU allows.
- :class:`HardwareLink`: python-can's interface from the drives file (``socketcan``, ``pcan``,
  ...), python-canopen's notifier thread, the monotonic wall clock; a cycle sleeps until its
  SYNC deadline and reports how late it woke.

Every frame the master sends or receives is logged with its bus time and SYNC period.
"""

from __future__ import annotations

import itertools
import math
import threading
import time
from collections.abc import Callable

import numpy as np

from sysid.dataset.can_frames import CanFrames
from sysid.errors import InputError
from sysid.model.drives_yaml import BusSpec

__all__ = ["BusClock", "FrameLog", "RehearsalLink", "HardwareLink", "frame_bits", "open_link"]

_CHANNELS = itertools.count()


def frame_bits(dlc: int) -> int:
    """Bits of a standard data frame with ``dlc`` data bytes, worst-case stuffing included."""
    body = 34 + 8 * dlc  # SOF, identifier, control, data, CRC: the stuffed part
    return body + (body - 1) // 4 + 13  # + stuff bits, CRC delimiter, ACK, EOF, intermission


class BusClock:
    """Bus time [s]: set by the cycle, advanced by each frame's transmission."""

    def __init__(self, bitrate: int) -> None:
        self.t = 0.0
        self.bitrate = bitrate

    def at_least(self, t: float) -> None:
        """Move the clock forward to ``t`` (never back)."""
        self.t = max(self.t, t)

    def transmit(self, dlc: int) -> float:
        """Stamp of a frame starting now; the clock moves past it."""
        stamp = self.t
        self.t += frame_bits(dlc) / self.bitrate
        return stamp


class FrameLog:
    """Frames seen by the master since the last :meth:`take`, with the SYNC period they fall in."""

    def __init__(self) -> None:
        self.cycle = 0
        self._rows: list[tuple[float, int, bytes, bool, int]] = []
        self._lock = threading.Lock()

    def add(self, t: float, can_id: int, data: bytes, tx: bool) -> None:
        with self._lock:
            self._rows.append((t, can_id, bytes(data), tx, self.cycle))

    def take(self) -> CanFrames:
        """The logged frames (in arrival order), emptying the log."""
        with self._lock:
            rows, self._rows = self._rows, []
        m = len(rows)
        data = np.zeros((m, 8), dtype=np.uint8)
        for k, r in enumerate(rows):
            data[k, : len(r[2])] = np.frombuffer(r[2], dtype=np.uint8)
        return CanFrames(np.array([r[0] for r in rows], dtype=float), np.array([r[1] for r in rows], dtype=np.int64),
                         np.array([len(r[2]) for r in rows], dtype=np.int64), data,
                         np.array([r[3] for r in rows], dtype=bool), np.array([r[4] for r in rows], dtype=np.int64))


def _network_class(on_send: Callable[[int, bytes], None]):
    import can
    import canopen

    class _Network(canopen.Network):
        """A python-canopen network whose sends are stamped on the bus clock and pumped."""

        clock: BusClock

        def send_message(self, can_id: int, data: bytes, remote: bool = False) -> None:
            payload = bytes(data)
            stamp = self.clock.transmit(len(payload))
            self.bus.send(can.Message(arbitration_id=can_id, data=payload, is_extended_id=False, timestamp=stamp))
            on_send(can_id, payload, stamp, self)

    return _Network


class RehearsalLink:
    """Master and emulated drives on python-can's ``virtual`` interface, in one thread, on bus time.

    Args:
        bus: the drives file's bus (its bitrate times the frames).
    """

    rehearsal = True

    def __init__(self, bus: BusSpec) -> None:
        import can

        channel = f"sysid-rehearsal-{next(_CHANNELS)}"
        self.clock = BusClock(bus.bitrate)
        self.log = FrameLog()
        self._pumping = False
        network_class = _network_class(self._sent)
        self._master_bus = can.Bus(interface="virtual", channel=channel, preserve_timestamps=True)
        self._drive_bus = can.Bus(interface="virtual", channel=channel, preserve_timestamps=True)
        self.network = network_class(self._master_bus)
        self.network.clock = self.clock
        self.drive_network = network_class(self._drive_bus)
        self.drive_network.clock = self.clock
        self.drives = None  # the emulated drives, attached to drive_network
        #: deliver after every send (SDO set-up); the cycle turns it off and pumps at its waits
        self.auto_pump = True

    def _sent(self, can_id: int, data: bytes, stamp: float, network) -> None:
        if network is self.network:
            self.log.add(stamp, can_id, data, True)
        if self.auto_pump:
            self.pump()

    def pump(self) -> None:
        """Deliver every queued frame to the other side, until both queues are empty."""
        if self._pumping:
            return
        self._pumping = True
        try:
            moved = True
            while moved:
                moved = False
                while (msg := self._drive_bus.recv(0)) is not None:
                    moved = True
                    self.drive_network.notify(msg.arbitration_id, msg.data, msg.timestamp)
                while (msg := self._master_bus.recv(0)) is not None:
                    moved = True
                    self.log.add(msg.timestamp, msg.arbitration_id, bytes(msg.data), False)
                    self.network.notify(msg.arbitration_id, msg.data, msg.timestamp)
        finally:
            self._pumping = False

    def now(self) -> float:
        """Bus time [s]."""
        return self.clock.t

    def wait_until(self, deadline: float) -> float:
        """Advance the bus (and the drives' physics) to ``deadline``; return 0 (never late)."""
        self.pump()
        if self.drives is not None:
            self.drives.deliver = self.pump  # an EMCY reaches the master when it is sent
            self.drives.advance_to(deadline)
        self.clock.at_least(deadline)
        self.pump()
        return 0.0

    def align(self, t: float) -> float:
        """The first tick of the emulated drives at or after ``t`` (SYNC then samples the physics on its tick)."""
        if self.drives is None:
            return t
        dt = self.drives.plant.dt
        return math.ceil(t / dt - 1e-9) * dt

    def wait_replies(self, ready: Callable[[], bool], timeout: float) -> bool:
        """Whether the expected replies arrived (they have, or never will: everything is pumped)."""
        self.pump()
        return ready()

    def close(self) -> None:
        """Shut both virtual buses."""
        self._master_bus.shutdown()
        self._drive_bus.shutdown()


class HardwareLink:
    """The drives file's bus through python-can and python-canopen's notifier thread, on wall time.

    Args:
        bus: interface, channel and bitrate.

    Raises:
        InputError: python-can cannot open the interface.
    """

    rehearsal = False
    auto_pump = True  # frames are delivered by the notifier thread

    def __init__(self, bus: BusSpec) -> None:
        import can

        self.clock = BusClock(bus.bitrate)
        self.log = FrameLog()
        self._t0 = time.monotonic()
        self._epoch: float | None = None
        self._event = threading.Condition()
        network_class = _network_class(self._sent)
        self.network = network_class()
        self.network.clock = self.clock
        link = self

        class _Logger(can.Listener):
            def on_message_received(self, msg) -> None:
                link._received(msg)

        self.network.listeners.append(_Logger())
        try:
            self.network.connect(interface=bus.interface, channel=bus.channel, bitrate=bus.bitrate)
        except (can.CanError, OSError, ValueError, ImportError) as exc:
            raise InputError(f"bus {bus.interface}:{bus.channel}: python-can cannot open it ({exc}); check the "
                             "interface, channel and that the adapter is up (e.g. ip link set can0 up type can "
                             f"bitrate {bus.bitrate})") from None

    def _received(self, msg) -> None:
        if self._epoch is None:
            self._epoch = msg.timestamp - self.now()
        self.log.add(msg.timestamp - self._epoch, msg.arbitration_id, bytes(msg.data), False)
        with self._event:
            self._event.notify_all()

    def _sent(self, can_id: int, data: bytes, stamp: float, network) -> None:
        self.log.add(self.now(), can_id, data, True)

    def now(self) -> float:
        """Seconds since the link opened (monotonic)."""
        t = time.monotonic() - self._t0
        self.clock.at_least(t)
        return t

    def wait_until(self, deadline: float) -> float:
        """Sleep until ``deadline``; return how late the wake-up was [s]."""
        delay = deadline - self.now()
        if delay > 0:
            time.sleep(delay)
        late = self.now() - deadline
        self.clock.t = self.now()
        return max(late, 0.0)

    def align(self, t: float) -> float:
        """``t`` (a real bus has no tick grid to meet)."""
        return t

    def wait_replies(self, ready: Callable[[], bool], timeout: float) -> bool:
        """Wait up to ``timeout`` [s] for ``ready()``."""
        end = time.monotonic() + timeout
        with self._event:
            while not ready():
                left = end - time.monotonic()
                if left <= 0:
                    return False
                self._event.wait(left)
        return True

    def close(self) -> None:
        """Disconnect from the bus."""
        self.network.disconnect()


def open_link(bus: BusSpec, rehearse: bool) -> RehearsalLink | HardwareLink:
    """The link for a rehearsal (virtual interface) or the drives file's bus.

    Raises:
        InputError: python-can/canopen missing (names the extra) or the bus cannot be opened.
    """
    try:
        import can  # noqa: F401
        import canopen  # noqa: F401
    except ImportError:
        raise InputError("--drives needs python-can and canopen: pip install 'sysid[canopen]'") from None
    import logging

    # python-canopen logs SDO aborts as warnings; sysid reports them itself, in one line (no stray stderr output
    # through logging's last-resort handler when the application configured none)
    logging.getLogger("canopen").addHandler(logging.NullHandler())
    return RehearsalLink(bus) if rehearse else HardwareLink(bus)
