"""Emulated CiA 402 drives: one python-canopen ``LocalNode`` per joint around sysid's simulated plant.

Each node holds the object dictionary of ``data/canopen/cia402_drive.eds`` and answers the
master's SDO requests itself (python-canopen's SDO server), so identity, supported modes,
PDO mapping and limits are read and written as on a real drive. At the NMT start the drive
takes its PDO layout from its own object dictionary (whatever the master mapped). The
physics is one :class:`~sysid.acquisition.plant.SimulatedRobot` for all joints (the joints
are coupled), stepped at its driver rate on the bus's own clock:

- at SYNC k (time t_k) the drive activates the target P_k received since SYNC k-1, runs its
  first tick of the period and sends TPDO1/TPDO2 with the values measured at t_k;
- over [t_k, t_k+1) its position reference follows the cubic Hermite curve from (P_k-1,
  V_k-1) to (P_k, V_k), V the velocity offsets 0x60B1 sent with the targets (cyclic
  synchronous position with one period of delay: the master sends targets ahead), with the
  curve's velocity and acceleration as the position loop's feed-forward;
- a quick stop (controlword 0x0002, acted on at reception) or a fault ramps the reference
  to rest at the quick-stop deceleration 0x6085 and holds it; a following error beyond
  0x6065 is a fault (statusword bit 13, EMCY 0x8611);
- a drive not in "operation enabled" holds its joint as a brake would and reports 0 mA;
- heartbeats (0x700 + id, period 0x1017) go out on the bus clock; a master heartbeat
  silent for longer than 0x1016 quick-stops the drive.

Injected faults (:class:`~sysid.acquisition.canopen.inject.Injection`): ``fault`` (the drive
faults at T, EMCY 0xFF00), ``heartbeat-loss`` (the drive's heartbeat stops at T).
"""

from __future__ import annotations

import math
import struct
from pathlib import Path

import numpy as np

from sysid.acquisition.canopen import cia402 as c
from sysid.acquisition.canopen.cia402 import JointScale
from sysid.acquisition.canopen.inject import Injection
from sysid.acquisition.canopen.node import DriveNode, load_eds
from sysid.acquisition.canopen.link import frame_bits
from sysid.acquisition.canopen.master import MASTER_ID
from sysid.acquisition.plant import SimulatedRobot
from sysid.errors import InputError
from sysid.model.drives_yaml import DrivesSpec

__all__ = ["EmulatedDrives"]

class EmulatedDrives:
    """n emulated drives on one network, driven by the bus clock.

    Args:
        plant: the simulated robot (its joints are the drives' joints, in order); reset here
            to rest at ``q_start``.
        drives: the drives spec (same joints as the plant).
        scale: unit conversion of these drives.
        q_start: (n,) pose [rad] the arm rests in before the run.
        injections: drive faults to inject (``fault``, ``heartbeat-loss``).
        t_zero: bus time [s] of trajectory time 0 (set by the master when known).
    """

    def __init__(self, plant: SimulatedRobot, drives: DrivesSpec, scale: JointScale, q_start: np.ndarray,
                 injections: tuple[Injection, ...] = ()) -> None:
        import canopen

        self.plant = plant
        self.spec = drives
        self.scale = scale
        self.n = plant.n
        self.period = drives.sync_period
        ratio = self.period / plant.dt
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise InputError(f"rehearsal: the SYNC period {1e3 * self.period:g} ms must be a multiple of the plant's "
                             f"driver period {1e3 * plant.dt:g} ms; change sync_period_ms")
        self.ticks_per_sync = int(round(ratio))
        od = load_eds()  # one dictionary for every node: each LocalNode keeps its own values (data_store)
        self.drives: list[DriveNode] = []
        for i, d in enumerate(drives.drives):
            node = canopen.LocalNode(d.node_id, od)
            node._write_callbacks.remove(node.nmt.on_write)  # heartbeats run on the bus clock, not a thread
            node.add_read_callback(self._live(i))
            node.set_data(0x1018, 4, struct.pack("<I", 0x1000 + d.node_id))
            self.drives.append(DriveNode(node, i))
        self.injections = tuple(i for i in injections if i.kind != "drop-sync")
        plant.reset(np.asarray(q_start, dtype=float), hold=True)
        self.q_hold = np.asarray(q_start, dtype=float).copy()
        self.r = self.q_hold.copy()  # reference now [rad]
        self.v = np.zeros(self.n)  # reference velocity [rad/s]
        self.a = np.zeros(self.n)
        self.decel = np.full(self.n, 1.0)  # [rad/s²] until the master writes 0x6085
        self.window = np.full(self.n, np.inf)  # [rad] until the master writes 0x6065
        self.enabled = np.zeros(self.n, dtype=bool)
        self.stopping = np.zeros(self.n, dtype=bool)
        self.p_prev = scale.counts(self.q_hold)
        self.p_cur = self.p_prev.copy()
        self.p_next = self.p_prev.copy()
        self.v_prev = np.zeros(self.n, dtype=np.int64)  # velocity offsets [milli-rpm] of the targets
        self.v_cur = np.zeros(self.n, dtype=np.int64)
        self.v_next = np.zeros(self.n, dtype=np.int64)
        self.by_node = {d.node_id: i for i, d in enumerate(drives.drives)}
        self.cubic = np.zeros((4, self.n))
        self._next_event = math.inf  # earliest heartbeat or watchdog deadline [s]
        self._next_injection = math.inf
        self._t_zero = math.inf
        self.t_act = 0.0
        self.current_sum = np.zeros(self.n)
        self.current_ticks = 0
        self.last_master_heartbeat = math.inf
        self.last_sync = math.inf
        # a drive watches SYNC with the drives file's max_missed_sync (a real drive: its SYNC/RPDO timeout)
        self.sync_timeout = drives.max_missed_sync * drives.sync_period + 0.5 * plant.dt
        self.network = None
        #: called after a frame sent between SYNCs (EMCY, heartbeat): the link delivers it at once
        self.deliver = lambda: None

    def _live(self, i: int):
        """SDO reads of the process values answer with the drive's state now."""
        def read(index: int, subindex: int, od) -> int | None:
            if index == 0x6041:
                return self.drives[i].statusword
            if index == 0x6064:
                return int(self.scale.counts(self._measured_q())[i])
            if index == 0x6061:
                return self.spec.drives[i].mode_code
            return None
        return read

    def _measured_q(self) -> np.ndarray:
        """Encoder positions now [rad] (the plant's quantisation)."""
        return self.plant._encoder(self.plant.state[0])

    # ------------------------------------------------------------------ wiring
    def attach(self, network) -> None:
        """Add the nodes to ``network`` and subscribe to SYNC, NMT, RPDOs and the master heartbeat."""
        self.network = network
        for d in self.drives:
            network.add_node(d.node)
            network.subscribe(c.RPDO1 + d.node.id, self._on_rpdo)
            network.subscribe(c.RPDO2 + d.node.id, self._on_rpdo)
        network.subscribe(0, self._on_nmt)
        network.subscribe(c.SYNC_ID, self._on_sync)
        network.subscribe(c.HEARTBEAT + MASTER_ID, self._on_master_heartbeat)

    def _on_nmt(self, can_id: int, data: bytes, timestamp: float) -> None:
        command, target = data[0], data[1]
        for d in self.drives:
            if target not in (0, d.node.id):
                continue
            if command == 0x01 and not d.operational:  # start: PDO layouts take effect
                d.rx = d.layouts(0x1400, 0x1600)
                d.tx = d.layouts(0x1800, 0x1A00)
                d.operational = True
                producer = int.from_bytes(d.node.get_data(0x1017, 0), "little") * 1e-3
                d.next_heartbeat = timestamp + producer if producer > 0 else math.inf
                self._schedule()
            elif command in (0x02, 0x80, 0x81, 0x82):
                d.operational = False

    def _on_master_heartbeat(self, can_id: int, data: bytes, timestamp: float) -> None:
        self.last_master_heartbeat = timestamp
        self._schedule()

    # ------------------------------------------------------------------ state machine
    def _controlword(self, d: DriveNode, cw: int) -> None:
        state = d.state
        if state == "fault":
            if cw & c.CW_FAULT_RESET:
                d.state, d.following_error = "switch on disabled", False
                self._refresh()
            return
        if cw & 0x02 == 0:  # disable voltage
            d.state = "switch on disabled"
        elif cw & 0x04 == 0:  # quick stop
            if state == "operation enabled":
                self._begin_stop(d, "quick stop active")
            elif state != "quick stop active":
                d.state = "switch on disabled"
        elif state == "quick stop active":
            return  # leaves only by disable voltage
        elif cw & 0x0F == 0x06:
            d.state = "ready to switch on"
        elif cw & 0x0F == 0x07 and state in ("ready to switch on", "operation enabled"):
            d.state = "switched on"
        elif cw & 0x0F == 0x0F and state in ("ready to switch on", "switched on"):
            i = d.index
            held = self.scale.counts(self.r)[i]  # the reference the drive holds: no jump on enable
            self.p_prev[i] = self.p_cur[i] = self.p_next[i] = held
            self.v_prev[i] = self.v_cur[i] = self.v_next[i] = 0
            self.v[i], self.a[i] = 0.0, 0.0
            rpm_s = int.from_bytes(d.node.get_data(0x6085, 0), "little")
            self.decel[i] = rpm_s * 2.0 * math.pi / 60.0 * 1000.0 / self.scale.k_vel[i]
            self.window[i] = int.from_bytes(d.node.get_data(0x6065, 0), "little") / self.scale.k_pos[i]
            d.state = "operation enabled"
            self._coefficients()
        self._refresh()

    def _begin_stop(self, d: DriveNode, state: str) -> None:
        d.state = state
        self._refresh()

    def _fault(self, d: DriveNode, code: int, following: bool = False) -> None:
        if d.state == "fault":
            return
        d.state, d.following_error = "fault", following or d.following_error
        self._refresh()
        d.node.set_data(0x603F, 0, struct.pack("<H", code))
        self.network.clock.at_least(self.plant.time)
        d.node.emcy.send(code, 0x01)
        self.deliver()

    def _on_rpdo(self, can_id: int, data: bytes, timestamp: float) -> None:
        d = self.drives[self.by_node[(can_id & 0x7F)]]
        for cob, objects, layout in d.rx:
            if cob != can_id or len(data) < layout.size:
                continue
            for (idx, sub), value in zip(objects, layout.unpack(bytes(data[:layout.size]))):
                if idx == 0x6040:
                    self._controlword(d, value)
                elif idx == 0x607A:
                    self.p_next[d.index] = value
                elif idx == 0x60B1:
                    self.v_next[d.index] = value

    # ------------------------------------------------------------------ physics
    def _coefficients(self) -> None:
        """The period's Hermite curves as cubics in x = (t - t_act)/T: (4, n) [rad]."""
        p0, p1 = self.scale.q(self.p_prev), self.scale.q(self.p_cur)
        m0, m1 = self.scale.dq(self.v_prev) * self.period, self.scale.dq(self.v_cur) * self.period
        self.cubic = np.stack([p0, m0, 3.0 * (p1 - p0) - 2.0 * m0 - m1, 2.0 * (p0 - p1) + m0 + m1])

    def _reference(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        dt, T = self.plant.dt, self.period
        x = (self.plant.time - self.t_act) / T  # position in the period, 0..1
        c0, c1, c2, c3 = self.cubic
        r = ((c3 * x + c2) * x + c1) * x + c0
        v = ((3.0 * c3 * x + 2.0 * c2) * x + c1) / T
        a = (6.0 * c3 * x + 2.0 * c2) / (T * T)
        if self.stopping.any():
            speed = np.maximum(np.abs(self.v) - self.decel * dt, 0.0)
            v_stop = np.copysign(speed, self.v)
            r = np.where(self.stopping, self.r + v_stop * dt, r)
            v = np.where(self.stopping, v_stop, v)
            a = np.where(self.stopping, 0.0, a)
        held = ~(self.enabled | self.stopping)
        if held.any():
            r, v, a = np.where(held, self.r, r), np.where(held, 0.0, v), np.where(held, 0.0, a)
        self.r, self.v = r, v
        return r, v, a

    def _refresh(self) -> None:
        """The per-joint state masks after a state change."""
        self.enabled = np.array([d.state == "operation enabled" for d in self.drives])
        self.stopping = np.array([d.state in ("quick stop active", "fault") for d in self.drives])
        self._schedule()

    def _tick(self):
        q_ref, dq_ref, ddq_ref = self._reference()
        meas = self.plant.step(q_ref, dq_ref, ddq_ref)
        self.current_sum += meas.current
        self.current_ticks += 1
        beyond = self.enabled & (np.abs(q_ref - meas.q) > self.window)
        for i in np.flatnonzero(beyond):
            self._fault(self.drives[i], 0x8611, following=True)
        return meas

    def _inject(self, t: float) -> None:
        pending = [self.t_zero + i.time for i in self.injections if t < self.t_zero + i.time - 1e-12]
        self._next_injection = min(pending, default=math.inf)
        for inj in self.injections:
            if t < self.t_zero + inj.time - 1e-12:
                continue
            d = self.drives[list(self.spec.joints).index(inj.joint)]
            if inj.kind == "fault" and d.state not in ("fault",) and not getattr(d, "_injected", False):
                d._injected = True
                self._fault(d, 0xFF00)
            elif inj.kind == "heartbeat-loss":
                d.heartbeat_lost = True

    @property
    def t_zero(self) -> float:
        """Bus time [s] of trajectory time 0 (the injections' origin)."""
        return self._t_zero

    @t_zero.setter
    def t_zero(self, value: float) -> None:
        self._t_zero = value
        self._next_injection = min((value + i.time for i in self.injections), default=math.inf)

    def _schedule(self) -> None:
        """The next time a heartbeat or a watchdog needs looking at."""
        beats = [d.next_heartbeat for d in self.drives if d.operational and not d.heartbeat_lost]
        watch = [self.last_master_heartbeat + self.spec.heartbeat_consumer, self.last_sync + self.sync_timeout] \
            if self.enabled.any() else []
        self._next_event = min(beats + watch, default=math.inf)

    def advance_to(self, t: float) -> None:
        """Run the ticks before bus time ``t`` and send the heartbeats due by then."""
        while self.plant.time < t - 1e-9:
            now = self.plant.time
            if now > self._next_event + 1e-9:
                self._heartbeats(now)
            if now >= self._next_injection - 1e-12:
                self._inject(now)
            self._tick()
        if t > self._next_event + 1e-9:  # due between the last tick and t (a SYNC period of one tick)
            self._heartbeats(t)

    def _heartbeats(self, t: float) -> None:
        consumer = self.spec.heartbeat_consumer
        # a heartbeat that would still be on the wire at t waits for the SYNC at t (SYNC wins arbitration)
        latest = t - 1e-9 - self.n * frame_bits(1) / self.spec.bus.bitrate
        for d in self.drives:
            if d.operational and not d.heartbeat_lost and d.next_heartbeat < latest:
                self.network.clock.at_least(d.next_heartbeat)
                self.network.send_message(c.HEARTBEAT + d.node.id, bytes([0x05]))
                self.deliver()
                producer = int.from_bytes(d.node.get_data(0x1017, 0), "little") * 1e-3
                d.next_heartbeat += producer
            if (d.state == "operation enabled" and math.isfinite(self.last_master_heartbeat)
                    and t - self.last_master_heartbeat > consumer):
                self._own_stop(d, 0x8130)  # heartbeat of the master lost
            if d.state == "operation enabled" and t - self.last_sync > self.sync_timeout:
                self._own_stop(d, 0x8100)  # SYNC lost: communication error
        self._schedule()

    def _own_stop(self, d: DriveNode, code: int) -> None:
        """The drive quick-stops by itself and says why (EMCY)."""
        self._begin_stop(d, "quick stop active")
        self.network.clock.at_least(self.plant.time)
        d.node.emcy.send(code, 0x11)
        self.deliver()

    def _on_sync(self, can_id: int, data: bytes, timestamp: float) -> None:
        self.advance_to(timestamp)
        self.last_sync = timestamp
        self._schedule()
        self.p_prev, self.p_cur = self.p_cur.copy(), self.p_next.copy()
        self.v_prev, self.v_cur = self.v_cur.copy(), self.v_next.copy()
        self.t_act = timestamp
        self._coefficients()
        averaged = self.current_sum / max(self.current_ticks, 1)
        meas = self._tick()
        self.current_sum[:], self.current_ticks = 0.0, 0
        enabled = np.array([d.state in ("operation enabled", "quick stop active", "fault") for d in self.drives])
        current = np.where(enabled, meas.current, 0.0)
        averaged = np.where(enabled, averaged, 0.0)
        values = {(0x6064, 0): self.scale.counts(meas.q), (0x606C, 0): self.scale.velocity(meas.dq),
                  (0x30D1, 2): self.scale.milliamps(current), (0x30D1, 1): self.scale.milliamps(averaged)}
        for d in self.drives:
            if not d.operational:
                continue
            i = d.index
            for cob, objects, layout in d.tx:
                out = []
                for idx, sub in objects:
                    if idx == 0x6041:
                        out.append(d.statusword)
                    elif (idx, sub) in values:
                        out.append(int(values[(idx, sub)][i]))
                    elif idx == 0x6061:
                        out.append(self.spec.drives[i].mode_code)
                    else:
                        out.append(int.from_bytes(d.node.get_data(idx, sub), "little", signed=True))
                self.network.send_message(cob, layout.pack(*out))
