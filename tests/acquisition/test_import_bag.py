"""ROS 2 bag import: bags written by rosbags (another writer), topics, effort units, clocks, bad bags."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin

from sysid.acquisition.import_bag import BagOptions, import_bag
from sysid.acquisition.import_common import ImportOptions
from sysid.dataset import read_joint_state_topics
from sysid.errors import DatasetError, InputError, JointMismatchError
from tests.acquisition.import_helpers import T0_NS, motion, write_bag

M = 300  # messages: 3 s at 100 Hz
STEP_NS = 10_000_000


def make_topics(robot, seed: int = 0) -> dict:
    """/joint_states over the identified joints in another order, plus a gripper; effort = current [A]."""
    rng = np.random.default_rng(seed)
    names = list(reversed(robot.joints)) + ["gripper"]
    stamps = T0_NS + np.arange(M) * STEP_NS
    q, dq = motion((stamps - T0_NS) * 1e-9, len(names), seed)
    return {"/joint_states": {"names": names, "stamp_ns": stamps, "log_ns": stamps + 1_500_000,
                              "position": q, "velocity": dq,
                              "effort": rng.uniform(-4, 4, (M, len(names)))}}


def order(robot, names: list[str]) -> list[int]:
    return [names.index(j) for j in robot.joints]


def test_rosbags_bag_imports_exact_values(tmp_path: Path, ever6) -> None:
    topics = make_topics(ever6)
    bag = write_bag(tmp_path / "run_bag", topics)
    js = topics["/joint_states"]
    cols = order(ever6, js["names"])
    res = import_bag(bag, ever6, BagOptions("A"))
    ds = res.dataset
    assert ds.names == ever6.joints and ds.n_samples == M
    np.testing.assert_array_equal(ds.t, np.arange(M) / 100.0)  # header stamps from the first one, 10 ms
    np.testing.assert_array_equal(ds.q, js["position"][:, cols])  # uniform stamps: no interpolation
    np.testing.assert_array_equal(ds.dq, js["velocity"][:, cols])
    np.testing.assert_array_equal(ds.current, js["effort"][:, cols])
    assert np.array_equal(ds.tau, ds.current * ever6.torque_per_amp())  # eq. 6, exactly
    meta = ds.metadata
    assert meta["measured"] == "current" and meta["import"]["time"] == "header stamp"
    assert meta["import"]["start_time_source_ns"] == T0_NS  # the epoch start is kept
    mcap_file = bag / "run_bag.mcap"
    assert meta["original"]["files"] == [{"file": "run_bag.mcap",
                                          "sha256": hashlib.sha256(mcap_file.read_bytes()).hexdigest()}]
    assert meta["import"]["joints"]["ignored_unknown"] == ["gripper"]
    # The bare .mcap file imports the same way.
    bare = import_bag(mcap_file, ever6, BagOptions("A")).dataset
    np.testing.assert_array_equal(bare.q, ds.q)


def test_effort_units(tmp_path: Path, ever6) -> None:
    topics = make_topics(ever6, seed=1)
    bag = write_bag(tmp_path / "b", topics)
    effort = topics["/joint_states"]["effort"][:, order(ever6, topics["/joint_states"]["names"])]
    ma = import_bag(bag, ever6, BagOptions("mA")).dataset
    np.testing.assert_array_equal(ma.current, effort * 1e-3)
    nm = import_bag(bag, ever6, BagOptions("Nm")).dataset
    np.testing.assert_array_equal(nm.tau, effort)
    np.testing.assert_array_equal(nm.current, effort / ever6.torque_per_amp())  # eq. 6 inverted
    assert nm.metadata["measured"] == "torque"
    with pytest.raises(InputError, match="--effort-unit"):
        BagOptions("Amp")  # type: ignore[arg-type]


def test_current_from_another_topic_with_offset_stamps(tmp_path: Path, ever6) -> None:
    topics = make_topics(ever6, seed=2)
    t = np.arange(M) * 0.01
    names = list(ever6.joints)
    current = 0.5 * np.sin(2 * np.pi * 0.7 * t[:, None] + np.arange(len(names)))
    offset = 3_000_000  # the current driver stamps 3 ms after the encoder driver
    shifted = 0.5 * np.sin(2 * np.pi * 0.7 * (t[:, None] + 0.003) + np.arange(len(names)))
    topics["/motor_currents"] = {"names": names[::-1], "stamp_ns": T0_NS + offset + np.arange(M) * STEP_NS,
                                 "effort": shifted[:, ::-1]}
    bag = write_bag(tmp_path / "two", topics)
    res = import_bag(bag, ever6, BagOptions("A", current_from="/motor_currents"))
    ds = res.dataset
    # The grid keeps the position samples where both topics have data: the first position
    # sample comes before the first current and is dropped.
    assert ds.n_samples == M - 1 and ds.metadata["import"]["start_time_source_ns"] == T0_NS + STEP_NS
    js = topics["/joint_states"]
    np.testing.assert_array_equal(ds.q, js["position"][1:, order(ever6, js["names"])])
    # Linear interpolation between 10 ms samples: <= h^2/8 max|I''| = 1.25e-5 s^2 * 0.5 (1.4 pi)^2 = 1.2e-4 A.
    np.testing.assert_allclose(ds.current, current[1:], rtol=0, atol=1.3e-4)
    assert ds.metadata["import"]["current_from"] == "/motor_currents"
    assert any("ignored the effort of /joint_states" in note for note in res.notes)


def test_zero_header_stamps_fall_back_to_log_time(tmp_path: Path, ever6) -> None:
    topics = make_topics(ever6, seed=3)
    topics["/joint_states"]["stamp_ns"] = np.zeros(M, dtype=np.int64)
    res = import_bag(write_bag(tmp_path / "z", topics), ever6, BagOptions("A"))
    assert res.dataset.n_samples == M and res.dataset.metadata["import"]["time"].startswith("log time")
    assert any("header stamp is zero" in note for note in res.notes)


def test_backwards_stamps_name_topic_and_message(tmp_path: Path, ever6) -> None:
    topics = make_topics(ever6, seed=4)
    stamps = topics["/joint_states"]["stamp_ns"].copy()
    stamps[40] -= 3 * STEP_NS
    topics["/joint_states"]["stamp_ns"] = stamps
    bag = write_bag(tmp_path / "back", topics)
    pattern = r"back topic /joint_states: time goes backwards at message 41 .*--stamp log"
    with pytest.raises(DatasetError, match=pattern):
        import_bag(bag, ever6, BagOptions("A"))
    assert import_bag(bag, ever6, BagOptions("A", stamp="log")).dataset.n_samples == M


def test_bad_bags(tmp_path: Path, ever6) -> None:
    topics = make_topics(ever6, seed=5)
    bag = write_bag(tmp_path / "ok", topics)
    mcap_file = bag / "ok.mcap"
    with pytest.raises(DatasetError, match=r"ok: no topic /joints in the bag; its JointState topics are "
                                           r"\['/joint_states'\]; choose one with --topic"):
        import_bag(bag, ever6, BagOptions("A", topic="/joints"))
    data = mcap_file.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(DatasetError, match=r"cut\.mcap: the file is truncated \(\d+ whole messages.*mcap recover"):
        import_bag(cut, ever6, BagOptions("A"))
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    with pytest.raises(DatasetError, match=r"empty\.mcap: the file is empty \(0 bytes\)"):
        import_bag(empty, ever6, BagOptions("A"))
    with pytest.raises(JointMismatchError, match=r"ok topic /joint_states: the log has joint\(s\) \['gripper'\]"):
        import_bag(bag, ever6, BagOptions("A"), ImportOptions(strict=True))
    sqlite = write_bag(tmp_path / "sq", topics, storage=StoragePlugin.SQLITE3)
    with pytest.raises(DatasetError, match=r"sq: the bag uses storage 'sqlite3'.*ros2 bag convert"):
        import_bag(sqlite, ever6, BagOptions("A"))


def test_missing_joint_and_nonfinite_effort(tmp_path: Path, ever6) -> None:
    topics = make_topics(ever6, seed=6)
    js = topics["/joint_states"]
    keep = [k for k, n in enumerate(js["names"]) if n != "r_joint2"]
    short = {"/joint_states": {**js, "names": [js["names"][k] for k in keep],
                               **{f: js[f][:, keep] for f in ("position", "velocity", "effort")}}}
    with pytest.raises(JointMismatchError, match=r"short topic /joint_states: the log lacks joint\(s\) \['r_joint2'\]"):
        import_bag(write_bag(tmp_path / "short", short), ever6, BagOptions("A"))
    js["effort"][17, js["names"].index("l_joint1")] = np.nan
    js["effort"][20, js["names"].index("gripper")] = np.nan  # an ignored joint may hold NaN
    with pytest.raises(DatasetError, match=r"nan topic /joint_states message 18: effort\[\d\] \(l_joint1\) is nan"):
        import_bag(write_bag(tmp_path / "nan", topics), ever6, BagOptions("A"))


def test_reader_keeps_log_time_order(tmp_path: Path, ever6) -> None:
    topics = make_topics(ever6, seed=7)
    contents = read_joint_state_topics(write_bag(tmp_path / "r", topics), ["/joint_states"])
    got = contents.topics["/joint_states"]
    assert contents.topic_types == {"/joint_states": "sensor_msgs/msg/JointState"}
    np.testing.assert_array_equal(got.log_ns, topics["/joint_states"]["log_ns"])
    np.testing.assert_array_equal(got.effort, topics["/joint_states"]["effort"])
