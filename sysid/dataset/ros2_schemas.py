"""ROS 2 message definitions and a vectorised CDR codec for ``sensor_msgs/msg/JointState``.

Every topic of a sysid dataset carries ``sensor_msgs/msg/JointState`` messages. The schema
text is the standard concatenated ``ros2msg`` form (the message, then each dependency after a
line of 80 ``=`` and a ``MSG: pkg/Type`` line) so ROS 2 tools, Foxglove, ``mcap_ros2`` and
``rosbags`` decode it without a ROS installation.

For a fixed joint list the CDR bytes of a JointState have a fixed layout: only the stamp and
the float64 values change from message to message. :func:`joint_state_layout` computes that
layout once as a numpy structured dtype, so a block of M messages is encoded or decoded with a
few array operations instead of M Python-level serialisations. The bytes are identical to
those of ``mcap_ros2``'s dynamic serialiser (little-endian CDR, no alignment before an empty
float64 sequence); the tests pin this. :func:`decode_joint_state` is the general per-message
decoder (either endianness, any frame_id) used when the fast path does not apply.
"""

from __future__ import annotations

import functools
import struct
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = [
    "JOINT_STATE",
    "JOINT_STATE_MSGDEF",
    "JointStateLayout",
    "DecodedJointState",
    "joint_state_layout",
    "encode_joint_states",
    "decode_joint_state",
    "decode_joint_states",
]

JOINT_STATE = "sensor_msgs/msg/JointState"
"""Schema name of every sysid topic."""

_SEPARATOR = "=" * 80
JOINT_STATE_MSGDEF = f"""\
# State of a set of joints: position [rad], velocity [rad/s], effort [N.m] (or [A] on
# /motor_current). All arrays are empty or have the length of name.
std_msgs/Header header

string[] name
float64[] position
float64[] velocity
float64[] effort

{_SEPARATOR}
MSG: std_msgs/Header
# Stamp and coordinate frame of stamped data.
builtin_interfaces/Time stamp
string frame_id

{_SEPARATOR}
MSG: builtin_interfaces/Time
# Time as seconds plus nanoseconds in [0, 1e9).
int32 sec
uint32 nanosec
"""
"""Concatenated ``ros2msg`` definition of JointState with its dependencies."""

_CDR_LE = b"\x00\x01\x00\x00"
_NS = 1_000_000_000
_FIELDS = ("position", "velocity", "effort")


@dataclass(frozen=True)
class JointStateLayout:
    """Fixed byte layout of a little-endian CDR JointState for one joint list.

    Attributes:
        names: joint names, in message order.
        counts: lengths of (position, velocity, effort); each 0 or ``len(names)``.
        frame_id: the header frame_id.
        template: one whole message (4-byte encapsulation header included) with zero stamp
            and zero values; its length is the message size in bytes.
        dtype: structured dtype of one message: ``sec`` (<i4), ``nanosec`` (<u4) and one
            ``(<f8, (n,))`` field per non-empty array, at their byte offsets.
        fixed: (size,) bool, True where the byte is the same in every message of the layout.
    """

    names: tuple[str, ...]
    counts: tuple[int, ...]
    frame_id: str
    template: bytes
    dtype: np.dtype
    fixed: np.ndarray

    @property
    def size(self) -> int:
        """Bytes per message."""
        return len(self.template)


@dataclass(frozen=True)
class DecodedJointState:
    """One decoded JointState; arrays are float64 [rad, rad/s, N·m or A], possibly empty."""

    sec: int
    nanosec: int
    frame_id: str
    names: tuple[str, ...]
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray


def _pad(offset: int, align: int) -> int:
    return (-offset) % align


def joint_state_layout(names: Sequence[str], counts: Sequence[int], frame_id: str = "") -> JointStateLayout:
    """Compute the CDR layout of a JointState with these names and array lengths.

    Args:
        names: joint names (n of them).
        counts: lengths of (position, velocity, effort), each 0 or n.
        frame_id: header frame id.

    Returns:
        The layout; offsets in ``dtype`` are from the start of the message.
    """
    body = bytearray(8)  # stamp: sec, nanosec (CDR offsets exclude the 4-byte header)
    fields: dict[str, tuple[str | tuple[str, tuple[int]], int]] = {
        "sec": ("<i4", 4),
        "nanosec": ("<u4", 8),
    }

    def add_string(text: str) -> None:
        raw = text.encode("utf-8")
        body.extend(bytes(_pad(len(body), 4)))
        body.extend(struct.pack("<I", len(raw) + 1) + raw + b"\x00")

    add_string(frame_id)
    body.extend(bytes(_pad(len(body), 4)))
    body.extend(struct.pack("<I", len(names)))
    for name in names:
        add_string(name)
    variable = [range(0, 8)]
    for field, count in zip(_FIELDS, counts):
        body.extend(bytes(_pad(len(body), 4)))
        body.extend(struct.pack("<I", count))
        if count:
            body.extend(bytes(_pad(len(body), 8)))
            fields[field] = (("<f8", (count,)), 4 + len(body))
            variable.append(range(len(body), len(body) + 8 * count))
            body.extend(bytes(8 * count))
    template = _CDR_LE + bytes(body)
    fixed = np.ones(len(template), dtype=bool)
    for span in variable:
        fixed[4 + span.start : 4 + span.stop] = False
    dtype = np.dtype(
        {
            "names": list(fields),
            "formats": [fmt for fmt, _ in fields.values()],
            "offsets": [off for _, off in fields.values()],
            "itemsize": len(template),
        }
    )
    return JointStateLayout(tuple(names), tuple(int(c) for c in counts), frame_id, template, dtype, fixed)


def encode_joint_states(
    layout: JointStateLayout,
    stamps_ns: np.ndarray,
    position: np.ndarray | None = None,
    velocity: np.ndarray | None = None,
    effort: np.ndarray | None = None,
) -> bytes:
    """Encode M JointState messages into one buffer of M * ``layout.size`` bytes.

    Args:
        layout: from :func:`joint_state_layout`; arrays given here must match its counts.
        stamps_ns: (M,) int64 header stamps [ns], >= 0.
        position: (M, n) [rad] or None when the layout has no positions.
        velocity: (M, n) [rad/s] or None.
        effort: (M, n) [N·m, or A on /motor_current] or None.

    Returns:
        The concatenated messages; message i is ``buf[i*size:(i+1)*size]``.
    """
    stamps = np.asarray(stamps_ns, dtype=np.int64)
    # Write into a bytearray: copies of a structured array do not keep the bytes between
    # its fields (names, padding), so the buffer itself is the output.
    buf = bytearray(layout.template * len(stamps))
    out = np.frombuffer(buf, dtype=layout.dtype)
    out["sec"] = stamps // _NS
    out["nanosec"] = stamps % _NS
    for field, values in zip(_FIELDS, (position, velocity, effort)):
        if values is not None:
            out[field] = values
    return bytes(buf)


@functools.lru_cache(maxsize=32)
def _cached_layout(names: tuple[str, ...], counts: tuple[int, int, int], frame_id: str) -> JointStateLayout:
    return joint_state_layout(names, counts, frame_id)  # once per topic, not per MCAP chunk


def _stacked(messages: Sequence[bytes | np.ndarray]) -> np.ndarray | None:
    """The payloads as one contiguous (M, bytes) uint8 array when they all have one length, else None."""
    widths = {item.shape[1] if isinstance(item, np.ndarray) else len(item) for item in messages}
    if len(widths) != 1:
        return None
    width = widths.pop()
    pieces = [item if isinstance(item, np.ndarray) else np.frombuffer(item, dtype=np.uint8).reshape(1, width)
              for item in messages]
    return np.ascontiguousarray(np.concatenate(pieces) if len(pieces) > 1 else pieces[0])


def _read_string(buf: memoryview, off: int, end: str) -> tuple[str, int]:
    off += _pad(off, 4)
    (length,) = struct.unpack_from(end + "I", buf, off)
    off += 4
    if off + length > len(buf):
        raise ValueError("string runs past the end of the message")
    text = bytes(buf[off : off + max(length - 1, 0)]).decode("utf-8")
    return text, off + length


def decode_joint_state(data: bytes) -> DecodedJointState:
    """Decode one CDR JointState of either endianness.

    Args:
        data: the message bytes, 4-byte encapsulation header included.

    Returns:
        The decoded message.

    Raises:
        ValueError: the bytes are not a well-formed CDR JointState.
    """
    if len(data) < 12 or data[0] != 0 or data[1] not in (0, 1):
        raise ValueError(f"not a plain CDR message (header {bytes(data[:4]).hex()})")
    end = "<" if data[1] == 1 else ">"
    buf = memoryview(data)[4:]
    try:
        sec, nanosec = struct.unpack_from(end + "iI", buf, 0)
        frame_id, off = _read_string(buf, 8, end)
        off += _pad(off, 4)
        (count,) = struct.unpack_from(end + "I", buf, off)
        off += 4
        names = []
        for _ in range(count):
            name, off = _read_string(buf, off, end)
            names.append(name)
        arrays = []
        for _ in _FIELDS:
            off += _pad(off, 4)
            (size,) = struct.unpack_from(end + "I", buf, off)
            off += 4
            if size:
                off += _pad(off, 8)
            values = np.frombuffer(buf, dtype=end + "f8", count=size, offset=off)
            arrays.append(values.astype(np.float64))
            off += 8 * size
    except (struct.error, UnicodeDecodeError) as exc:
        raise ValueError(f"malformed JointState ({exc})") from None
    return DecodedJointState(sec, nanosec, frame_id, tuple(names), *arrays)


def decode_joint_states(
    messages: Sequence[bytes | np.ndarray],
) -> tuple[np.ndarray, tuple[str, ...], list[np.ndarray]]:
    """Decode the JointState messages of one topic, which must all name the same joints.

    Uses the vectorised fixed-layout path when every message has the layout of the first
    one (what sysid writes), else decodes message by message.

    Args:
        messages: M >= 1 message payloads, each bytes-like or a (k, bytes) uint8 array of k
            payloads of one length (the rows an MCAP chunk of sysid's gives,
            :class:`sysid.dataset.mcap_reader._Scan`), in order.

    Returns:
        (stamps, names, [position, velocity, effort]): stamps (M,) int64 [ns]; each array
        (M, n) float64, or (M, 0) when that field is empty in every message.

    Raises:
        ValueError: a malformed message, or messages naming different joints or carrying
            different array lengths (the text says which message).
    """
    rows = _stacked(messages)  # (M, bytes) when every payload has one length, else None
    if rows is None:
        messages = [m for item in messages for m in (item if isinstance(item, np.ndarray) else [item])]
    first = decode_joint_state(bytes(rows[0]) if rows is not None else messages[0])
    counts = (len(first.position), len(first.velocity), len(first.effort))
    layout = _cached_layout(tuple(first.names), counts, first.frame_id)
    if rows is not None and rows.shape[1] == layout.size and rows[0, 1] == 1:
        template = np.frombuffer(layout.template, dtype=np.uint8)
        if (rows[:, layout.fixed] == template[layout.fixed]).all():
            rec = rows.view(layout.dtype)[:, 0]
            stamps = rec["sec"].astype(np.int64) * _NS + rec["nanosec"].astype(np.int64)
            arrays = [
                rec[f].astype(np.float64) if c else np.zeros((len(rows), 0))
                for f, c in zip(_FIELDS, counts)
            ]
            return stamps, first.names, arrays
    if rows is not None:
        messages = [memoryview(row) for row in rows]
    stamps = np.empty(len(messages), dtype=np.int64)
    columns: list[list[np.ndarray]] = [[], [], []]
    for i, data in enumerate(messages):
        msg = first if i == 0 else decode_joint_state(data)
        if msg.names != first.names:
            raise ValueError(
                f"message {i} names joints {list(msg.names)}, message 0 names {list(first.names)}"
            )
        for col, values, count in zip(columns, (msg.position, msg.velocity, msg.effort), counts):
            if len(values) != count:
                raise ValueError(f"message {i} has {len(values)} values where message 0 has {count}")
            col.append(values)
        stamps[i] = msg.sec * _NS + msg.nanosec
    arrays = [np.stack(col) if c else np.zeros((len(messages), 0)) for col, c in zip(columns, counts)]
    return stamps, first.names, arrays
