"""The CiA 402 subset sysid drives: objects, controlwords, the statusword's states, PDO layouts, units.

One process data layout, written by the master over SDO and read back by the emulated drives
from their object dictionaries:

======== ========================================= ===========================================
RPDO1    0x607A target position (32), 0x60B1      COB-ID 0x200 + node, event-driven (255): taken
         velocity offset (32, the target's         at the next SYNC; sent every period
         velocity: feed-forward)
RPDO2    0x6040 controlword (16)                   COB-ID 0x300 + node, event-driven (255): acts
                                                   on reception; sent when it changes and with
                                                   every master heartbeat
TPDO1    0x6041 statusword (16), 0x6064 position   COB-ID 0x180 + node, on every SYNC (type 1)
         actual value (32)
TPDO2    0x606C velocity actual value (32), the    COB-ID 0x280 + node, on every SYNC (type 1)
         current object 0x30D1:02 or :01 (32)
======== ========================================= ===========================================

Units: positions in motor encoder increments, velocities in motor milli-rpm (0x60A9 = 10⁻³
rpm), currents in mA; :class:`JointScale` converts them to the joint's SI values.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

import numpy as np

from sysid.model.drives import MotorSpec
from sysid.model.drives_yaml import DriveSpec

__all__ = [
    "CW_SHUTDOWN", "CW_SWITCH_ON", "CW_ENABLE", "CW_QUICK_STOP", "CW_DISABLE_VOLTAGE", "CW_FAULT_RESET",
    "SW_FOLLOWING_ERROR", "SW_FAULT", "SW_WARNING", "VELOCITY_MILLI_RPM", "SYNC_ID", "SYNC_OVERFLOW",
    "RPDO1", "RPDO2", "TPDO1", "TPDO2", "EMCY", "HEARTBEAT", "state_of", "is_quick_stop", "is_enabled",
    "JointScale", "pack_rpdo", "unpack_rpdo", "pack_controlword", "unpack_controlword", "pack_tpdo1", "unpack_tpdo1",
    "pack_tpdo2", "unpack_tpdo2",
    "mapping_entry",
]

CW_SHUTDOWN = 0x0006
CW_SWITCH_ON = 0x0007
CW_ENABLE = 0x000F
CW_QUICK_STOP = 0x0002
CW_DISABLE_VOLTAGE = 0x0000
CW_FAULT_RESET = 0x0080

SW_FAULT = 1 << 3
SW_WARNING = 1 << 7
SW_FOLLOWING_ERROR = 1 << 13

#: 0x60A9 value: velocity in 10⁻³ rpm (prefix 0xFD = 10⁻³, unit 0xB4 = rpm, 0x47 = per minute).
VELOCITY_MILLI_RPM = 0xFDB44700

SYNC_ID = 0x080
#: The SYNC counter runs 1..240 (CiA 301, 0x1019).
SYNC_OVERFLOW = 240
RPDO1, RPDO2, TPDO1, TPDO2, EMCY, HEARTBEAT = 0x200, 0x300, 0x180, 0x280, 0x080, 0x700

_RPDO = struct.Struct("<ii")
_CONTROLWORD = struct.Struct("<H")
_TPDO1 = struct.Struct("<Hi")
_TPDO2 = struct.Struct("<ii")


def state_of(statusword: int) -> str:
    """The CiA 402 state a statusword reports."""
    sw = int(statusword)
    if sw & 0x4F == 0x08:
        return "fault"
    if sw & 0x4F == 0x0F:
        return "fault reaction active"
    if sw & 0x4F == 0x40:
        return "switch on disabled"
    if sw & 0x4F == 0x00:
        return "not ready to switch on"
    return {0x21: "ready to switch on", 0x23: "switched on", 0x27: "operation enabled",
            0x07: "quick stop active"}.get(sw & 0x6F, "unknown")


def is_quick_stop(statusword: int) -> bool:
    """True in "quick stop active"."""
    return int(statusword) & 0x6F == 0x07


def is_enabled(statusword: int) -> bool:
    """True in "operation enabled"."""
    return int(statusword) & 0x6F == 0x27


def mapping_entry(index: int, subindex: int, bits: int) -> int:
    """A PDO mapping parameter value (index << 16 | subindex << 8 | bit length)."""
    return (index << 16) | (subindex << 8) | bits


def pack_rpdo(target: int, velocity: int) -> bytes:
    """RPDO1 bytes: target counts, velocity offset [milli-rpm]."""
    return _RPDO.pack(target, velocity)


def unpack_rpdo(data: bytes) -> tuple[int, int]:
    """(target counts, velocity offset milli-rpm) of RPDO1 bytes."""
    return _RPDO.unpack(bytes(data[:8]))


def pack_controlword(controlword: int) -> bytes:
    """RPDO2 bytes."""
    return _CONTROLWORD.pack(controlword)


def unpack_controlword(data: bytes) -> int:
    """The controlword of RPDO2 bytes."""
    return _CONTROLWORD.unpack(bytes(data[:2]))[0]


def pack_tpdo1(statusword: int, position: int) -> bytes:
    """TPDO1 bytes."""
    return _TPDO1.pack(statusword, position)


def unpack_tpdo1(data: bytes) -> tuple[int, int]:
    """(statusword, position counts) of TPDO1 bytes."""
    return _TPDO1.unpack(bytes(data[:6]))


def pack_tpdo2(velocity: int, current_ma: int) -> bytes:
    """TPDO2 bytes."""
    return _TPDO2.pack(velocity, current_ma)


def unpack_tpdo2(data: bytes) -> tuple[int, int]:
    """(velocity milli-rpm, current mA) of TPDO2 bytes."""
    return _TPDO2.unpack(bytes(data[:8]))


@dataclass(frozen=True)
class JointScale:
    """Drive units ↔ joint SI units for n joints.

    ``q = offset + sign · counts / k_pos``, ``dq = sign · v / k_vel``, ``I = sign · mA / 1000``
    with ``k_pos = counts_per_rev · N / 2π`` [counts/rad] and ``k_vel = N · 60 / 2π · 1000``
    [milli-rpm per rad/s].

    Attributes:
        sign, offset, k_pos, k_vel: (n,) arrays.
    """

    sign: np.ndarray
    offset: np.ndarray
    k_pos: np.ndarray
    k_vel: np.ndarray

    @classmethod
    def of(cls, drives: tuple[DriveSpec, ...], motors: tuple[MotorSpec | None, ...]) -> JointScale:
        """The scale of these drives with these motors (gear ratios).

        Raises:
            InputError: a joint without a motor.
        """
        from sysid.errors import InputError

        missing = [d.joint for d, m in zip(drives, motors) if m is None]
        if missing:
            raise InputError(f"drives: joints {missing} have no motor (gear ratio) in the motors file; add them")
        gear = np.array([m.gear_ratio for m in motors if m is not None], dtype=float)
        cpr = np.array([d.counts_per_rev for d in drives], dtype=float)
        return cls(np.array([d.sign for d in drives], dtype=float), np.array([d.offset for d in drives], dtype=float),
                   cpr * gear / (2.0 * math.pi), gear * 60.0 / (2.0 * math.pi) * 1000.0)

    def q(self, counts: np.ndarray) -> np.ndarray:
        """Joint positions [rad] of position counts (..., n)."""
        return self.offset + self.sign * np.asarray(counts, dtype=float) / self.k_pos

    def counts(self, q: np.ndarray) -> np.ndarray:
        """Position counts (int64) of joint positions [rad] (..., n)."""
        return np.round((np.asarray(q, dtype=float) - self.offset) * self.sign * self.k_pos).astype(np.int64)

    def dq(self, velocity: np.ndarray) -> np.ndarray:
        """Joint velocities [rad/s] of drive velocities [milli-rpm]."""
        return self.sign * np.asarray(velocity, dtype=float) / self.k_vel

    def velocity(self, dq: np.ndarray) -> np.ndarray:
        """Drive velocities [milli-rpm] (int64) of joint velocities [rad/s]."""
        return np.round(np.asarray(dq, dtype=float) * self.sign * self.k_vel).astype(np.int64)

    def current(self, milliamps: np.ndarray) -> np.ndarray:
        """Joint-direction currents [A] of drive currents [mA]."""
        return self.sign * np.asarray(milliamps, dtype=float) / 1000.0

    def milliamps(self, current: np.ndarray) -> np.ndarray:
        """Drive currents [mA] (int64) of joint-direction currents [A]."""
        return np.round(np.asarray(current, dtype=float) * self.sign * 1000.0).astype(np.int64)

    def rpm(self, dq: np.ndarray) -> np.ndarray:
        """Motor speeds [rpm] of joint speeds [rad/s] (magnitudes, float)."""
        return np.abs(np.asarray(dq, dtype=float)) * self.k_vel / 1000.0
