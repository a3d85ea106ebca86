"""Reading a drives YAML: the CANopen bus and the CiA 402 drive behind each joint.

Format (``sysid record ROBOT traj.csv --drives drives.yaml``)::

    bus:
      interface: socketcan        # a python-can interface name (socketcan, pcan, kvaser, virtual, ...)
      channel: can0
      bitrate: 1000000            # [bit/s]
    sync_period_ms: 10            # the SYNC (and log) period
    heartbeat:
      producer_ms: 100            # each drive's 0x1017; the master produces its own at this period
      consumer_ms: 250            # a drive (or the master) silent longer than this is lost
    max_missed_sync: 3            # a run of this many missed SYNC deadlines stops the run
    defaults:                     # optional, merged under every joint entry
      counts_per_rev: 16384
    joints:
      r_joint1:
        node_id: 1
        counts_per_rev: 16384     # motor encoder increments per motor turn (0x6064 unit)
        sign: 1                   # +1 or -1: drive direction against the joint axis
        offset_deg: 0.0           # joint angle at position 0 (or offset: [rad])
        mode: csp                 # csp (0x6060 = 8, default) or cst (10)
        current: instantaneous    # 0x30D1:02 (default) or averaged (0x30D1:01), in mA
        following_error_deg: 5    # 0x6065 window, joint side (default 5 deg)

The joint angle is ``offset + sign * 2π * counts / (counts_per_rev * N)`` with the gear ratio
N of the motors file; velocities travel in motor milli-rpm (0x60A9 set to 10⁻³ rpm) and
currents in mA.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from sysid.errors import InputError

__all__ = ["BusSpec", "DriveSpec", "DrivesSpec", "load_drives", "parse_drives", "MODES", "CURRENT_OBJECTS"]

#: Operation modes: name -> 0x6060 value.
MODES: dict[str, int] = {"csp": 8, "cst": 10}
#: Current objects: name -> (index, subindex).
CURRENT_OBJECTS: dict[str, tuple[int, int]] = {"instantaneous": (0x30D1, 2), "averaged": (0x30D1, 1)}

_TOP_KEYS = {"bus", "sync_period_ms", "heartbeat", "max_missed_sync", "defaults", "joints"}
_JOINT_KEYS = {"node_id", "counts_per_rev", "sign", "offset", "offset_deg", "mode", "current", "following_error_deg"}


def _fail(where: str, what: str, fix: str) -> InputError:
    return InputError(f"{where}: {what}; {fix}")


@dataclass(frozen=True)
class BusSpec:
    """The CAN bus as python-can opens it.

    Attributes:
        interface: python-can interface name (``socketcan``, ``pcan``, ``kvaser``, ``virtual``, ...).
        channel: interface channel (``can0``, ``PCAN_USBBUS1``, ...).
        bitrate: [bit/s], > 0.
    """

    interface: str = "socketcan"
    channel: str = "can0"
    bitrate: int = 1_000_000

    def __post_init__(self) -> None:
        if not self.interface or not isinstance(self.interface, str):
            raise InputError(f"bus.interface: expected a python-can interface name, got {self.interface!r}")
        if isinstance(self.bitrate, bool) or not isinstance(self.bitrate, int) or self.bitrate <= 0:
            raise InputError(f"bus.bitrate: expected a positive integer [bit/s], got {self.bitrate!r}; e.g. 1000000")


@dataclass(frozen=True)
class DriveSpec:
    """One joint's CiA 402 drive.

    Attributes:
        joint: the joint name (the robot's).
        node_id: CANopen node id, 1..126 (127 is the master's heartbeat).
        counts_per_rev: motor encoder increments per motor revolution, > 0.
        sign: +1 or -1, the drive's positive direction against the joint's.
        offset: joint angle [rad] at drive position 0.
        mode: ``csp`` (0x6060 = 8) or ``cst`` (10).
        current: ``instantaneous`` (0x30D1:02) or ``averaged`` (0x30D1:01).
        following_error: following-error window on the joint side [rad], > 0.
    """

    joint: str
    node_id: int
    counts_per_rev: int = 16384
    sign: int = 1
    offset: float = 0.0
    mode: str = "csp"
    current: str = "instantaneous"
    following_error: float = math.radians(5.0)

    def __post_init__(self) -> None:
        where = f"joints.{self.joint}"
        if isinstance(self.node_id, bool) or not isinstance(self.node_id, int) or not 1 <= self.node_id <= 126:
            raise _fail(where, f"node_id must be an integer in 1..126, got {self.node_id!r}",
                        "set the drive's node id (127 is the master's heartbeat id)")
        cpr = self.counts_per_rev
        if isinstance(cpr, bool) or not isinstance(cpr, int) or cpr <= 0:
            raise _fail(where, f"counts_per_rev must be a positive integer, got {self.counts_per_rev!r}",
                        "give the encoder increments per motor turn (e.g. 16384)")
        if self.sign not in (1, -1):
            raise _fail(where, f"sign must be 1 or -1, got {self.sign!r}", "use 1 or -1")
        if not math.isfinite(self.offset):
            raise _fail(where, f"offset must be finite, got {self.offset!r}", "give offset_deg in degrees")
        if self.mode not in MODES:
            raise _fail(where, f"mode must be one of {sorted(MODES)}, got {self.mode!r}", "use csp (default) or cst")
        if self.current not in CURRENT_OBJECTS:
            raise _fail(where, f"current must be one of {sorted(CURRENT_OBJECTS)}, got {self.current!r}",
                        "use instantaneous (0x30D1:02) or averaged (0x30D1:01)")
        if not (math.isfinite(self.following_error) and self.following_error > 0):
            raise _fail(where, f"following_error_deg must be > 0, got {math.degrees(self.following_error)!r}",
                        "give the window in degrees, e.g. 5")

    @property
    def mode_code(self) -> int:
        """The 0x6060 value."""
        return MODES[self.mode]

    @property
    def current_object(self) -> tuple[int, int]:
        """(index, subindex) of the current object."""
        return CURRENT_OBJECTS[self.current]


@dataclass(frozen=True)
class DrivesSpec:
    """The bus, its timing and every joint's drive.

    Attributes:
        bus: the CAN bus.
        drives: one :class:`DriveSpec` per joint, in the file's order.
        sync_period: SYNC period [s], > 0 (the log period).
        heartbeat_producer: heartbeat period of drives and master [s], > 0.
        heartbeat_consumer: silence after which a node is lost [s], > producer.
        max_missed_sync: missed SYNC deadlines in a row that stop the run, >= 1.
        source: the file read ("" when built in code).
    """

    bus: BusSpec
    drives: tuple[DriveSpec, ...]
    sync_period: float = 0.01
    heartbeat_producer: float = 0.1
    heartbeat_consumer: float = 0.25
    max_missed_sync: int = 3
    source: str = ""

    def __post_init__(self) -> None:
        where = self.source or "drives"
        if not self.drives:
            raise _fail(where, "no joints", "list every recorded joint under joints:")
        ids = [d.node_id for d in self.drives]
        dup = sorted({i for i in ids if ids.count(i) > 1})
        if dup:
            raise _fail(where, f"node ids {dup} are used by more than one joint", "give every drive its own node id")
        names = [d.joint for d in self.drives]
        if len(set(names)) != len(names):
            raise _fail(where, "a joint is listed twice", "list each joint once")
        if not (math.isfinite(self.sync_period) and 0.0002 <= self.sync_period <= 1.0):
            raise _fail(where, f"sync_period_ms must be in [0.2, 1000], got {1e3 * self.sync_period!r}",
                        "use e.g. 10 (100 Hz) or 1 (1 kHz)")
        if not (math.isfinite(self.heartbeat_producer) and self.heartbeat_producer > 0):
            raise _fail(where, f"heartbeat.producer_ms must be > 0, got {1e3 * self.heartbeat_producer!r}",
                        "use e.g. 100")
        if not (math.isfinite(self.heartbeat_consumer) and self.heartbeat_consumer > self.heartbeat_producer):
            raise _fail(where, f"heartbeat.consumer_ms ({1e3 * self.heartbeat_consumer:g}) must exceed producer_ms "
                        f"({1e3 * self.heartbeat_producer:g})", "use e.g. 2.5 times the producer time")
        missed = self.max_missed_sync
        if isinstance(missed, bool) or not isinstance(missed, int) or missed < 1:
            raise _fail(where, f"max_missed_sync must be an integer >= 1, got {self.max_missed_sync!r}", "use e.g. 3")

    @property
    def joints(self) -> tuple[str, ...]:
        """Joint names in the file's order."""
        return tuple(d.joint for d in self.drives)

    @property
    def rate(self) -> float:
        """SYNC rate [Hz]."""
        return 1.0 / self.sync_period

    def for_joints(self, joints: tuple[str, ...] | list[str]) -> DrivesSpec:
        """The drives of these joints, in this order.

        Raises:
            InputError: a joint without a drive.
        """
        by = {d.joint: d for d in self.drives}
        missing = [j for j in joints if j not in by]
        if missing:
            raise _fail(self.source or "drives", f"no drive for joints {missing}", "add them under joints:")
        return DrivesSpec(self.bus, tuple(by[j] for j in joints), self.sync_period, self.heartbeat_producer,
                          self.heartbeat_consumer, self.max_missed_sync, self.source)


def _number(data: Mapping[str, Any], key: str, where: str, default: float) -> float:
    value = data.get(key, default)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _fail(where, f"{key} must be a number, got {value!r}", f"write {key}: <number>")
    return float(value)


def _integer(data: Mapping[str, Any], key: str, where: str, default: int) -> int:
    value = data.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int):
        raise _fail(where, f"{key} must be an integer, got {value!r}", f"write {key}: <integer>")
    return value


def _mapping(value: Any, where: str) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise _fail(where, f"expected a mapping, got {type(value).__name__}",
                    "see the drives.yaml format in docs/stages/record-real.md")
    return value


def _unknown(data: Mapping[str, Any], allowed: set[str], where: str) -> None:
    extra = sorted(set(data) - allowed)
    if extra:
        raise _fail(where, f"unknown keys {extra}", f"use only {sorted(allowed)}")


def _drive(joint: str, entry: Mapping[str, Any], where: str) -> DriveSpec:
    _unknown(entry, _JOINT_KEYS, where)
    if "offset" in entry and "offset_deg" in entry:
        raise _fail(where, "both offset and offset_deg", "give one of them")
    offset = (math.radians(_number(entry, "offset_deg", where, 0.0)) if "offset_deg" in entry
              else _number(entry, "offset", where, 0.0))
    if "node_id" not in entry:
        raise _fail(where, "no node_id", "give the drive's CANopen node id (1..126)")
    file = where.rsplit(": joints.", 1)[0]
    try:
        return _drive_spec(joint, entry, where, offset)
    except InputError as exc:
        raise InputError(f"{file}: {exc}") from None


def _drive_spec(joint: str, entry: Mapping[str, Any], where: str, offset: float) -> DriveSpec:
    return DriveSpec(
        joint=str(joint), node_id=_integer(entry, "node_id", where, 0),
        counts_per_rev=_integer(entry, "counts_per_rev", where, 16384), sign=_integer(entry, "sign", where, 1),
        offset=offset, mode=str(entry.get("mode", "csp")).lower(), current=str(entry.get("current", "instantaneous")),
        following_error=math.radians(_number(entry, "following_error_deg", where, 5.0)),
    )


def parse_drives(data: Any, where: str = "drives.yaml") -> DrivesSpec:
    """Build the drives spec from parsed YAML.

    Raises:
        InputError: a missing or unknown key, or a value out of range (one line naming it).
    """
    data = _mapping(data, where)
    _unknown(data, _TOP_KEYS, where)
    bus = _mapping(data.get("bus", {}), f"{where}: bus")
    _unknown(bus, {"interface", "channel", "bitrate"}, f"{where}: bus")
    bus_spec = BusSpec(str(bus.get("interface", "socketcan")), str(bus.get("channel", "can0")),
                       _integer(bus, "bitrate", f"{where}: bus", 1_000_000))
    heartbeat = _mapping(data.get("heartbeat", {}), f"{where}: heartbeat")
    _unknown(heartbeat, {"producer_ms", "consumer_ms"}, f"{where}: heartbeat")
    defaults = _mapping(data.get("defaults", {}), f"{where}: defaults")
    joints = _mapping(data.get("joints"), f"{where}: joints") if "joints" in data else {}
    drives = tuple(_drive(j, {**defaults, **_mapping(e, f"{where}: joints.{j}")}, f"{where}: joints.{j}")
                   for j, e in joints.items())
    return DrivesSpec(
        bus=bus_spec, drives=drives, sync_period=1e-3 * _number(data, "sync_period_ms", where, 10.0),
        heartbeat_producer=1e-3 * _number(heartbeat, "producer_ms", f"{where}: heartbeat", 100.0),
        heartbeat_consumer=1e-3 * _number(heartbeat, "consumer_ms", f"{where}: heartbeat", 250.0),
        max_missed_sync=_integer(data, "max_missed_sync", where, 3), source=where,
    )


def load_drives(path: str | Path) -> DrivesSpec:
    """Read a drives YAML file.

    Raises:
        FileFormatError: the file is missing or not YAML.
        InputError: a bad key or value.
    """
    from sysid.errors import FileFormatError

    path = Path(path)
    if not path.is_file():
        raise FileFormatError(f"--drives {path}: file not found; give the path of a drives.yaml")
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = f" at line {mark.line + 1}" if mark is not None else ""
        raise FileFormatError(f"--drives {path}: invalid YAML{line}; fix the syntax") from None
    return parse_drives(data, where=str(path))
