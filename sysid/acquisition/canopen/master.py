"""The CANopen master's setup of the drives over SDO, and its per-period messages.

:func:`configure` runs before anything moves, for every drive in turn: read the identity
(0x1018) and the supported modes (0x6502) and refuse a drive without the mode asked for;
set the mode (0x6060), the velocity unit (0x60A9 = 10⁻³ rpm), the heartbeats (0x1017, and
0x1016 watching the master) and the SYNC period (0x1006); map RPDO1, TPDO1 and TPDO2 (the
layout of :mod:`.cia402`: each PDO disabled, its mapping cleared, written, counted, its
transmission type set, then enabled); write the limits (software position limits 0x607D,
following-error window 0x6065, max motor speed 0x6080, quick-stop deceleration 0x6085);
read the measured position (0x6064). :class:`Master` then sends SYNC (with the 1..240
counter), RPDO1 (target and velocity offset) and RPDO2 (controlword), its heartbeat and NMT commands.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

import numpy as np

from sysid.acquisition.canopen import cia402 as c
from sysid.acquisition.canopen.cia402 import JointScale
from sysid.errors import InputError, LimitViolationError
from sysid.model.drives_yaml import DrivesSpec

__all__ = ["MASTER_ID", "DriveLimits", "NodeInfo", "Master", "configure"]

#: Node id of the master's heartbeat (0x700 + 127); a drive may not use it.
MASTER_ID = 127


@dataclass(frozen=True)
class DriveLimits:
    """Joint-side limits written to the drives, each (n,).

    Attributes:
        lower, upper: position range [rad].
        velocity: speed limit [rad/s] (inf: the drive's default is kept).
        acceleration: quick-stop deceleration [rad/s²].
    """

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


@dataclass(frozen=True)
class NodeInfo:
    """What a drive said about itself.

    Attributes:
        joint: its joint. node_id: its node id.
        vendor, product, revision, serial: 0x1018:01..04.
        modes: 0x6502 bit field.
        position: measured joint position [rad] before the run.
    """

    joint: str
    node_id: int
    vendor: int
    product: int
    revision: int
    serial: int
    modes: int
    position: float

    def as_dict(self) -> dict:
        """JSON-friendly form (the recording's metadata)."""
        return {"joint": self.joint, "node_id": self.node_id, "vendor_id": f"0x{self.vendor:08X}",
                "product_code": f"0x{self.product:08X}", "revision": f"0x{self.revision:08X}", "serial": self.serial,
                "supported_modes": f"0x{self.modes:08X}", "position_rad": self.position}


def _sdo_error(joint: str, node_id: int, what: str, exc: Exception) -> InputError:
    return InputError(f"drive {joint} (node {node_id}): {what} failed over SDO ({exc}); check the node id, bitrate, "
                      "wiring and that the drive is powered")


def _write(node, index: int, sub: int | None, fmt: str, value: int, joint: str) -> None:
    from canopen.sdo.exceptions import SdoError

    try:
        node.sdo.download(index, sub or 0, struct.pack(fmt, value))
    except SdoError as exc:
        raise _sdo_error(joint, node.id, f"writing 0x{index:04X}:{sub or 0:02X} = {value}", exc) from None


def _read(node, index: int, sub: int, fmt: str, joint: str) -> int:
    from canopen.sdo.exceptions import SdoError

    try:
        return struct.unpack(fmt, node.sdo.upload(index, sub)[: struct.calcsize(fmt)])[0]
    except (SdoError, struct.error) as exc:
        raise _sdo_error(joint, node.id, f"reading 0x{index:04X}:{sub:02X}", exc) from None


def _map(node, comm: int, mapping: int, cob: int, entries: list[int], transmission: int, joint: str) -> None:
    _write(node, comm, 1, "<I", 0x80000000 | cob, joint)  # disable while mapping
    _write(node, mapping, 0, "<B", 0, joint)
    for s, entry in enumerate(entries, 1):
        _write(node, mapping, s, "<I", entry, joint)
    _write(node, mapping, 0, "<B", len(entries), joint)
    _write(node, comm, 2, "<B", transmission, joint)
    _write(node, comm, 1, "<I", cob, joint)


def configure(network, drives: DrivesSpec, scale: JointScale, limits: DriveLimits, eds) -> list[NodeInfo]:
    """Check, map and limit every drive (module docstring); return what each reported.

    Raises:
        InputError: a drive that does not answer, lacks the mode, or rejects a write.
        LimitViolationError: a drive's measured position outside the joint's range.
    """
    import canopen

    infos = []
    for i, d in enumerate(drives.drives):
        if d.node_id == MASTER_ID:
            raise InputError(f"drive {d.joint}: node id {MASTER_ID} is the master's heartbeat id; renumber the drive")
        node = canopen.RemoteNode(d.node_id, eds)
        network.add_node(node)
        ident = [_read(node, 0x1018, s, "<I", d.joint) for s in (1, 2, 3, 4)]
        modes = _read(node, 0x6502, 0, "<I", d.joint)
        if not modes & (1 << (d.mode_code - 1)):
            raise InputError(f"drive {d.joint} (node {d.node_id}): supported modes 0x6502 = 0x{modes:08X} lack "
                             f"{d.mode.upper()} (mode {d.mode_code}); choose another mode in the drives file")
        _write(node, 0x6060, 0, "<b", d.mode_code, d.joint)
        _write(node, 0x60A9, 0, "<I", c.VELOCITY_MILLI_RPM, d.joint)
        _write(node, 0x1006, 0, "<I", int(round(drives.sync_period * 1e6)), d.joint)
        _write(node, 0x1017, 0, "<H", int(round(drives.heartbeat_producer * 1e3)), d.joint)
        _write(node, 0x1016, 1, "<I", (MASTER_ID << 16) | int(round(drives.heartbeat_consumer * 1e3)), d.joint)
        target = (0x6071, 0, 16) if d.mode == "cst" else (0x607A, 0, 32)
        _map(node, 0x1400, 0x1600, c.RPDO1 + d.node_id, [c.mapping_entry(*target), c.mapping_entry(0x60B1, 0, 32)],
             255, d.joint)
        _map(node, 0x1401, 0x1601, c.RPDO2 + d.node_id, [c.mapping_entry(0x6040, 0, 16)], 255, d.joint)
        _map(node, 0x1800, 0x1A00, c.TPDO1 + d.node_id,
             [c.mapping_entry(0x6041, 0, 16), c.mapping_entry(0x6064, 0, 32)], 1, d.joint)
        _map(node, 0x1801, 0x1A01, c.TPDO2 + d.node_id,
             [c.mapping_entry(0x606C, 0, 32), c.mapping_entry(*d.current_object, 32)], 1, d.joint)
        lo, hi = scale.counts(limits.lower)[i], scale.counts(limits.upper)[i]
        _write(node, 0x607D, 1, "<i", int(min(lo, hi)), d.joint)
        _write(node, 0x607D, 2, "<i", int(max(lo, hi)), d.joint)
        _write(node, 0x6065, 0, "<I", int(math.ceil(d.following_error * scale.k_pos[i])), d.joint)
        if math.isfinite(limits.velocity[i]):
            _write(node, 0x6080, 0, "<I", int(math.ceil(scale.rpm(limits.velocity[i:i + 1])[0])), d.joint)
        decel = limits.acceleration[i] if math.isfinite(limits.acceleration[i]) else 10.0
        _write(node, 0x6085, 0, "<I", int(math.ceil(scale.rpm(np.array([decel]))[0])), d.joint)
        counts = _read(node, 0x6064, 0, "<i", d.joint)
        q = float(scale.offset[i] + scale.sign[i] * counts / scale.k_pos[i])
        tol = 1e-6
        if not (limits.lower[i] - tol <= q <= limits.upper[i] + tol):
            raise LimitViolationError(
                f"drive {d.joint} (node {d.node_id}): measured position {math.degrees(q):.2f} deg is outside the joint "
                f"range [{math.degrees(limits.lower[i]):.2f}, {math.degrees(limits.upper[i]):.2f}] deg; check sign and "
                "offset in the drives file, or move the joint into its range by hand")
        infos.append(NodeInfo(d.joint, d.node_id, *ident, modes, q))
    return infos


class Master:
    """The master's messages: SYNC, RPDO1, heartbeat and NMT, on a python-canopen network.

    Args:
        network: the link's network (its nodes added by :func:`configure`).
        drives: the drives file.
    """

    def __init__(self, network, drives: DrivesSpec) -> None:
        self.network = network
        self.ids = [d.node_id for d in drives.drives]
        self._sent: list[int | None] = [None] * len(self.ids)

    def nmt(self, command: int) -> None:
        """An NMT command to every node (0x01 start, 0x80 pre-operational)."""
        self.network.send_message(0x000, bytes([command, 0]))

    def sync(self, cycle: int) -> None:
        """SYNC with the counter byte of period ``cycle`` (1..240)."""
        self.network.send_message(c.SYNC_ID, bytes([cycle % c.SYNC_OVERFLOW + 1]))

    def command(self, controlwords: np.ndarray | int, targets: np.ndarray, velocities: np.ndarray,
                refresh: bool = False) -> None:
        """To every drive: its controlword (RPDO2) when it changed or ``refresh``, then target counts and
        velocity offset [milli-rpm] (RPDO1), each (n,)."""
        cws = np.broadcast_to(np.asarray(controlwords, dtype=np.int64), (len(self.ids),))
        for k, (node_id, cw, target, velocity) in enumerate(zip(self.ids, cws.tolist(), np.asarray(targets).tolist(),
                                                                np.asarray(velocities).tolist())):
            if refresh or self._sent[k] != cw:
                self.network.send_message(c.RPDO2 + node_id, c.pack_controlword(cw))
                self._sent[k] = cw
            self.network.send_message(c.RPDO1 + node_id, c.pack_rpdo(target, velocity))

    def heartbeat(self) -> None:
        """The master's heartbeat (operational)."""
        self.network.send_message(c.HEARTBEAT + MASTER_ID, bytes([0x05]))
