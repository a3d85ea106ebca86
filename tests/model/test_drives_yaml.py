"""drives.yaml: the bus, the timing and one CiA 402 drive per joint, validated with one-line errors."""

from __future__ import annotations

import math

import pytest

from sysid.errors import FileFormatError, InputError
from sysid.model.drives_yaml import load_drives, parse_drives

GOOD = {
    "bus": {"interface": "pcan", "channel": "PCAN_USBBUS1", "bitrate": 500000},
    "sync_period_ms": 5,
    "heartbeat": {"producer_ms": 50, "consumer_ms": 150},
    "max_missed_sync": 2,
    "defaults": {"counts_per_rev": 4096},
    "joints": {"j1": {"node_id": 3, "sign": -1, "offset_deg": 90, "current": "averaged"},
               "j2": {"node_id": 4, "mode": "CST", "following_error_deg": 2, "counts_per_rev": 2048}},
}


def test_a_full_file_parses_into_its_values():
    spec = parse_drives(GOOD, "d.yaml")
    assert (spec.bus.interface, spec.bus.channel, spec.bus.bitrate) == ("pcan", "PCAN_USBBUS1", 500000)
    assert spec.sync_period == pytest.approx(0.005) and spec.rate == pytest.approx(200.0)
    assert (spec.heartbeat_producer, spec.heartbeat_consumer, spec.max_missed_sync) == (0.05, 0.15, 2)
    j1, j2 = spec.drives
    assert (j1.node_id, j1.sign, j1.counts_per_rev, j1.mode_code, j1.current_object) == (3, -1, 4096, 8, (0x30D1, 1))
    assert j1.offset == pytest.approx(math.pi / 2)
    assert (j2.mode_code, j2.current_object, j2.counts_per_rev) == (10, (0x30D1, 2), 2048)
    assert j2.following_error == pytest.approx(math.radians(2))
    assert spec.for_joints(["j2", "j1"]).joints == ("j2", "j1")


def test_defaults_are_csp_instantaneous_current_10_ms():
    spec = parse_drives({"joints": {"a": {"node_id": 1}}})
    d = spec.drives[0]
    assert (d.mode, d.current, d.sign, d.offset, d.counts_per_rev) == ("csp", "instantaneous", 1, 0.0, 16384)
    assert (spec.sync_period, spec.bus.interface, spec.bus.bitrate) == (0.01, "socketcan", 1_000_000)


@pytest.mark.parametrize("change, fragment", [
    ({"joints": {"a": {"node_id": 1}, "b": {"node_id": 1}}}, "node ids [1]"),
    ({"joints": {"a": {"node_id": 200}}}, "node_id must be an integer in 1..126"),
    ({"joints": {"a": {}}}, "no node_id"),
    ({"joints": {"a": {"node_id": 1, "sign": 2}}}, "sign must be 1 or -1"),
    ({"joints": {"a": {"node_id": 1, "mode": "pp"}}}, "mode must be one of"),
    ({"joints": {"a": {"node_id": 1, "current": "0x6078"}}}, "current must be one of"),
    ({"joints": {"a": {"node_id": 1, "gear": 3}}}, "unknown keys ['gear']"),
    ({"joints": {"a": {"node_id": 1}}, "sync_period_ms": 0}, "sync_period_ms must be in"),
    ({"joints": {"a": {"node_id": 1}}, "heartbeat": {"producer_ms": 100, "consumer_ms": 50}}, "must exceed"),
    ({"joints": {"a": {"node_id": 1}}, "bus": {"bitrate": "fast"}}, "bitrate must be an integer"),
    ({"joints": {}}, "no joints"),
])
def test_bad_values_fail_with_one_line_naming_them(change, fragment):
    with pytest.raises(InputError) as err:
        parse_drives(change, "d.yaml")
    assert fragment in str(err.value) and "d.yaml" in str(err.value) and "\n" not in str(err.value)


def test_a_joint_without_a_drive_is_named():
    with pytest.raises(InputError, match=r"no drive for joints \['zz'\]"):
        parse_drives(GOOD).for_joints(["j1", "zz"])


def test_files_missing_or_not_yaml_are_file_format_errors(tmp_path):
    with pytest.raises(FileFormatError, match="not found"):
        load_drives(tmp_path / "none.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("joints: [\n")
    with pytest.raises(FileFormatError, match="invalid YAML"):
        load_drives(bad)
