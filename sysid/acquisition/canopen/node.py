"""One emulated CiA 402 drive's node: the shipped EDS, the CiA 402 state and the PDO layouts read from its dictionary."""

from __future__ import annotations

import math
import struct
from pathlib import Path

from sysid.acquisition.canopen import cia402 as c

__all__ = ["DriveNode", "eds_path", "load_eds"]

_FORMATS = {(8, True): "b", (8, False): "B", (16, True): "h", (16, False): "H", (32, True): "i", (32, False): "I"}


def eds_path() -> Path:
    """The shipped EDS of the CiA 402 subset (``sysid_data/canopen/cia402_drive.eds``)."""
    from importlib.resources import files

    return Path(str(files("sysid_data"))) / "canopen" / "cia402_drive.eds"


_EDS_CACHE: dict[str, object] = {}


def load_eds():
    """The shipped EDS parsed once per process (python-canopen's ObjectDictionary; treat as read-only)."""
    import canopen

    key = str(eds_path())
    if key not in _EDS_CACHE:
        _EDS_CACHE[key] = canopen.import_od(key)
    return _EDS_CACHE[key]


class DriveNode:
    """One emulated drive: its python-canopen ``LocalNode`` (object dictionary, SDO server), its CiA 402
    state and the process-data layout it took at the NMT start.

    Args:
        node: the LocalNode. index: its joint's column.
    """

    def __init__(self, node, index: int) -> None:
        self.node = node
        self.index = index
        self.state = "switch on disabled"
        self.following_error = False
        self.rx: list[tuple[int, int, struct.Struct]] = []  # (cob id, [(index, sub)], struct)
        self.tx: list[tuple[int, list[tuple[int, int]], struct.Struct]] = []
        self.operational = False
        self.heartbeat_lost = False
        self.next_heartbeat = math.inf

    @property
    def statusword(self) -> int:
        base = {"switch on disabled": 0x0040, "ready to switch on": 0x0021, "switched on": 0x0023,
                "operation enabled": 0x1027, "quick stop active": 0x0007, "fault": 0x0008}[self.state]
        return base | 0x0200 | (c.SW_FOLLOWING_ERROR if self.following_error else 0)

    def u32(self, index: int, sub: int = 0) -> int:
        return int.from_bytes(self.node.get_data(index, sub), "little", signed=False)

    def layouts(self, comm: int, mapping: int) -> list[tuple[int, list[tuple[int, int]], struct.Struct]]:
        """The enabled PDOs of a direction: (COB-ID, mapped objects, struct)."""
        od = self.node.object_dictionary
        out = []
        for k in range(2):
            cob = self.u32(comm + k, 1)
            count = int.from_bytes(self.node.get_data(mapping + k, 0), "little")
            if cob & 0x80000000 or count == 0:
                continue
            objects, fmt = [], "<"
            for s in range(1, count + 1):
                entry = self.u32(mapping + k, s)
                idx, sub, bits = entry >> 16, (entry >> 8) & 0xFF, entry & 0xFF
                var = od[idx] if not hasattr(od[idx], "subindices") else od[idx][sub]
                signed = var.data_type in (0x2, 0x3, 0x4)
                fmt += _FORMATS[(bits, signed)]
                objects.append((idx, sub))
            out.append((cob & 0x7FF, objects, struct.Struct(fmt)))
        return out
