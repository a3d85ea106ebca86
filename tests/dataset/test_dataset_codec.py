"""The vectorised JointState CDR codec agrees byte for byte with mcap_ros2 and rosbags."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap_ros2._dynamic import generate_dynamic, serialize_dynamic
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from sysid.dataset.ros2_schemas import (
    JOINT_STATE,
    JOINT_STATE_MSGDEF,
    decode_joint_state,
    decode_joint_states,
    encode_joint_states,
    joint_state_layout,
)

ENCODE = serialize_dynamic(JOINT_STATE, JOINT_STATE_MSGDEF)[JOINT_STATE]
DECODE = generate_dynamic(JOINT_STATE, JOINT_STATE_MSGDEF)[JOINT_STATE]

names_st = st.lists(st.text(min_size=1, max_size=9), min_size=1, max_size=5, unique=True)
finite = st.floats(allow_nan=False, allow_infinity=False)


def _split(buf: bytes, size: int) -> list[bytes]:
    return [buf[i : i + size] for i in range(0, len(buf), size)]


@settings(max_examples=60, derandomize=True, deadline=None)
@given(
    names=names_st,
    mask=st.tuples(st.booleans(), st.booleans(), st.booleans()),
    frame_id=st.text(max_size=5),
    data=st.data(),
)
def test_encoding_matches_mcap_ros2_and_decodes_back(
    names: list[str], mask: tuple[bool, bool, bool], frame_id: str, data: st.DataObject
) -> None:
    n = len(names)
    m = data.draw(st.integers(1, 4))
    stamps = np.array(data.draw(st.lists(st.integers(0, 2**31 * 10**9 - 1), min_size=m, max_size=m)))
    arrays = [
        np.array(data.draw(st.lists(finite, min_size=m * n, max_size=m * n))).reshape(m, n) if on else None
        for on in mask
    ]
    layout = joint_state_layout(names, tuple(n if on else 0 for on in mask), frame_id)  # type: ignore[arg-type]
    messages = _split(encode_joint_states(layout, stamps, *arrays), layout.size)
    for i, raw in enumerate(messages):
        ref = {
            "header": {"stamp": {"sec": int(stamps[i] // 10**9), "nanosec": int(stamps[i] % 10**9)}, "frame_id": frame_id},
            "name": names,
            **{f: list(a[i]) if a is not None else [] for f, a in zip(("position", "velocity", "effort"), arrays)},
        }
        assert ENCODE(ref) == raw
        other = DECODE(raw)
        assert list(other.name) == names and other.header.frame_id == frame_id
    got_stamps, got_names, got = decode_joint_states(messages)
    np.testing.assert_array_equal(got_stamps, stamps)
    assert got_names == tuple(names)
    for a, b in zip(arrays, got):
        if a is None:
            assert b.shape == (m, 0)
        else:
            assert a.tobytes() == b.tobytes()  # bit exact, -0.0 included


def test_big_endian_and_varying_frame_ids_take_the_general_path() -> None:
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(JOINT_STATE_MSGDEF, JOINT_STATE))
    msg_cls = store.types[JOINT_STATE]
    time_cls = store.types["builtin_interfaces/msg/Time"]
    header_cls = store.types["std_msgs/msg/Header"]
    raws = []
    for i, frame in enumerate(["", "world", "w"]):
        msg = msg_cls(
            header=header_cls(stamp=time_cls(sec=i, nanosec=5), frame_id=frame),
            name=["a", "bb"],
            position=np.array([1.0 + i, 2.0]),
            velocity=np.array([], dtype=np.float64),
            effort=np.array([3.0, -4.0]),
        )
        raws.append(bytes(store.serialize_cdr(msg, JOINT_STATE, little_endian=i != 1)))
    assert raws[1][1] == 0  # big-endian encapsulation
    stamps, names, (pos, vel, eff) = decode_joint_states(raws)
    np.testing.assert_array_equal(stamps, [5, 10**9 + 5, 2 * 10**9 + 5])
    assert names == ("a", "bb") and vel.shape == (3, 0)
    np.testing.assert_array_equal(pos[:, 0], [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(eff, [[3.0, -4.0]] * 3)


def test_inconsistent_names_and_malformed_bytes_raise_value_error() -> None:
    a = joint_state_layout(["a", "b"], (2, 0, 0))
    b = joint_state_layout(["a", "c"], (2, 0, 0))
    ra = encode_joint_states(a, np.array([1]), np.zeros((1, 2)))
    rb = encode_joint_states(b, np.array([2]), np.zeros((1, 2)))
    with pytest.raises(ValueError, match="message 1 names joints"):
        decode_joint_states([ra, rb])
    with pytest.raises(ValueError):
        decode_joint_state(ra[:-3])
    with pytest.raises(ValueError, match="not a plain CDR"):
        decode_joint_state(b"\x00\x03" + ra[2:])
