"""Raw CAN frames in a dataset: the ``/can/frames`` topic of a CANopen recording.

Every frame the master sent or received goes into the recording beside the JointState
topics, one message each, as ``sysid_msgs/msg/CanFrame`` (schema text below, ``ros2msg``,
so Foxglove and ``rosbags`` decode it): its bus time, identifier, data, direction and the
SYNC period it belongs to. The master numbers SYNC periods from 0 and counts every
deadline, so a SYNC that never went out shows as a period without a SYNC frame.

The CDR bytes have a fixed 32-byte layout, so blocks of frames are encoded and decoded
with numpy structured arrays.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sysid.errors import DatasetError

__all__ = ["CAN_FRAME", "CAN_FRAME_MSGDEF", "CAN_TOPIC", "CanFrames", "encode_can_frames", "decode_can_frames",
           "read_can_frames"]

CAN_TOPIC = "/can/frames"
CAN_FRAME = "sysid_msgs/msg/CanFrame"
_SEPARATOR = "=" * 80
CAN_FRAME_MSGDEF = f"""\
# One CAN 2.0 frame of a CANopen recording.
builtin_interfaces/Time stamp
uint32 id
uint8 dlc
uint8[8] data
bool tx
uint32 cycle

{_SEPARATOR}
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
"""

_NS = 1_000_000_000
_DTYPE = np.dtype({
    "names": ["encap", "sec", "nanosec", "id", "dlc", "data", "tx", "cycle"],
    "formats": ["<u4", "<i4", "<u4", "<u4", "u1", ("u1", (8,)), "u1", "<u4"],
    "offsets": [0, 4, 8, 12, 16, 17, 25, 28],
    "itemsize": 32,
})
_CDR_LE = np.frombuffer(b"\x00\x01\x00\x00", dtype="<u4")[0]


@dataclass(frozen=True, eq=False)
class CanFrames:
    """M CAN frames in time order.

    Attributes:
        t: (M,) bus time [s].
        can_id: (M,) 11-bit identifiers.
        dlc: (M,) data lengths 0..8.
        data: (M, 8) uint8 payloads (zero past dlc).
        tx: (M,) bool, sent by the master.
        cycle: (M,) SYNC period index of each frame.
    """

    t: np.ndarray
    can_id: np.ndarray
    dlc: np.ndarray
    data: np.ndarray
    tx: np.ndarray
    cycle: np.ndarray

    def __post_init__(self) -> None:
        m = len(self.t)
        if any(len(a) != m for a in (self.can_id, self.dlc, self.data, self.tx, self.cycle)) or \
                np.shape(self.data)[1:] != (8,):
            raise DatasetError(f"CAN frames: expected arrays of one length M and data (M, 8), got {m} and "
                               f"{np.shape(self.data)}")

    def __len__(self) -> int:
        return len(self.t)

    def select(self, mask: np.ndarray) -> CanFrames:
        """The frames where ``mask`` (M,) is True."""
        return CanFrames(self.t[mask], self.can_id[mask], self.dlc[mask], self.data[mask], self.tx[mask],
                         self.cycle[mask])

    def payload(self, k: int) -> bytes:
        """Data bytes of frame k."""
        return bytes(self.data[k, : int(self.dlc[k])])


def encode_can_frames(frames: CanFrames) -> np.ndarray:
    """CDR messages of M frames, (M, 32) uint8 (stamps as t rounded to 1 ns)."""
    ns = np.round(np.asarray(frames.t, dtype=float) * _NS).astype(np.int64)
    rec = np.zeros(len(frames), dtype=_DTYPE)
    rec["encap"] = _CDR_LE
    rec["sec"], rec["nanosec"] = ns // _NS, ns % _NS
    rec["id"], rec["dlc"], rec["data"] = frames.can_id, frames.dlc, frames.data
    rec["tx"], rec["cycle"] = frames.tx, frames.cycle
    return rec.view(np.uint8).reshape(len(frames), 32)


def decode_can_frames(messages: list[bytes] | list[memoryview]) -> CanFrames:
    """Decode ``sysid_msgs/msg/CanFrame`` messages written by :func:`encode_can_frames`.

    Raises:
        DatasetError: a message of another size or encoding.
    """
    if any(len(m) != 32 for m in messages):
        raise DatasetError(f"{CAN_TOPIC}: expected 32-byte little-endian CDR CanFrame messages; re-record the file")
    rec = np.frombuffer(b"".join(bytes(m) for m in messages), dtype=_DTYPE)
    if len(rec) and (rec["encap"] != _CDR_LE).any():
        raise DatasetError(f"{CAN_TOPIC}: expected little-endian CDR; re-record the file")
    t = rec["sec"].astype(np.int64) * _NS + rec["nanosec"].astype(np.int64)
    return CanFrames(t * 1e-9, rec["id"].astype(np.int64), rec["dlc"].astype(np.int64), rec["data"].copy(),
                     rec["tx"].astype(bool), rec["cycle"].astype(np.int64))


def read_can_frames(path: str | os.PathLike[str]) -> CanFrames:
    """The ``/can/frames`` topic of a recording, in log-time order.

    Raises:
        DatasetError: no such topic, or the file is not MCAP.
    """
    from mcap.reader import make_reader

    path = Path(path)
    msgs: list[tuple[int, bytes]] = []
    try:
        with open(path, "rb") as stream:
            for _schema, channel, message in make_reader(stream).iter_messages(topics=[CAN_TOPIC]):
                msgs.append((message.log_time, message.data))
    except (OSError, ValueError) as exc:
        raise DatasetError(f"{path}: cannot read its {CAN_TOPIC} topic ({exc}); give a CANopen recording") from None
    if not msgs:
        raise DatasetError(f"{path}: no {CAN_TOPIC} topic; only `sysid record --drives` recordings hold CAN frames")
    msgs.sort(key=lambda m: m[0])
    return decode_can_frames([m for _, m in msgs])
