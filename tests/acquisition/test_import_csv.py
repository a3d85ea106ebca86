"""CSV import: column templates and maps, units, joint matching, eq. 6, metadata, bad files."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from sysid.acquisition.import_common import ImportOptions, parse_joint_map
from sysid.acquisition.import_csv import CsvOptions, import_csv, load_column_map
from sysid.errors import DatasetError, InputError, JointMismatchError
from tests.acquisition.import_helpers import motion, write_csv

N = 250


def data(n_joints: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """t [s] at 100 Hz from 3 s, smooth q [rad] and dq [rad/s], random current [A] (N, n)."""
    rng = np.random.default_rng(seed)
    t = 3.0 + np.arange(N) / 100.0
    q, dq = motion(t, n_joints, seed)
    return t, q, dq, rng.uniform(-5, 5, (N, n_joints))


def test_csv_imports_exact_values_in_model_order(tmp_path: Path, ever6) -> None:
    log_names = list(reversed(ever6.joints)) + ["l_gripper"]  # another order, plus an extra joint
    t, q, dq, cur = data(len(log_names))
    header = ["t"] + [f"{j}.{k}" for j in log_names for k in ("q", "dq", "i")]
    cols = [t] + [a[:, k] for k in range(len(log_names)) for a in (q, dq, cur)]
    src = write_csv(tmp_path / "log.csv", header, np.column_stack(cols))
    before = src.read_bytes()
    res = import_csv(src, ever6)
    ds = res.dataset
    order = [log_names.index(j) for j in ever6.joints]
    assert ds.names == ever6.joints
    np.testing.assert_array_equal(ds.t, np.arange(N) / 100.0)  # from 0 on the log's own 10 ms grid
    np.testing.assert_array_equal(ds.q, q[:, order])  # uniform log: no interpolation, exact
    np.testing.assert_array_equal(ds.dq, dq[:, order])
    np.testing.assert_array_equal(ds.current, cur[:, order])
    nk = np.array([m.gear_ratio * m.torque_constant for m in ever6.motors])
    assert np.array_equal(ds.tau, cur[:, order] * nk)  # eq. 6, tau = N*K*I, exactly
    meta = ds.metadata
    assert meta["source"] == "import" and meta["measured"] == "current" and meta["robot"] == "ever6"
    assert meta["original"]["sha256"] == hashlib.sha256(before).hexdigest() and meta["original"]["file"] == "log.csv"
    assert meta["sample_time_s"] == pytest.approx(0.01, abs=1e-12) and set(meta["motors"]) == set(ever6.joints)
    assert meta["import"]["joints"]["ignored_unknown"] == ["l_gripper"]
    assert meta["import"]["columns"]["l_joint1"] == {"position": "l_joint1.q", "velocity": "l_joint1.dq",
                                                     "current": "l_joint1.i"}
    assert any("l_gripper" in note for note in res.notes)
    assert src.read_bytes() == before  # the input is never modified


def test_units_degrees_milliseconds_milliamps(tmp_path: Path, ever6) -> None:
    t, q, dq, cur = data(ever6.dof, seed=1)
    header = ["time_ms"] + [f"{j}/pos" for j in ever6.joints] + [f"{j}/vel" for j in ever6.joints] + \
        [f"{j}/cur" for j in ever6.joints]
    src = write_csv(tmp_path / "deg.csv", header, np.column_stack([t * 1000.0, q, dq, cur]), delimiter=";")
    csv = CsvOptions(time_col="time_ms", time_unit="ms", angle_unit="deg", position="{joint}/pos",
                     velocity="{joint}/vel", current="{joint}/cur", current_unit="mA", delimiter=";")
    ds = import_csv(src, ever6, csv).dataset
    np.testing.assert_array_equal(ds.q, q * (np.pi / 180.0))  # the same single multiplication
    np.testing.assert_array_equal(ds.dq, dq * (np.pi / 180.0))
    np.testing.assert_array_equal(ds.current, cur * 1e-3)
    # t*1000 printed in ms: the step is 10 ms up to float rounding of the printed values (< 1 ns).
    np.testing.assert_allclose(ds.t, np.arange(N) / 100.0, rtol=0, atol=1e-9)
    assert ds.metadata["import"]["time"] == {"column": "time_ms", "unit": "ms", "first_value": 3000.0}


def test_torque_log_gives_current_by_eq6_inverted(tmp_path: Path, ever6) -> None:
    t, q, dq, tau = data(ever6.dof, seed=2)
    header = ["t"] + [f"{j}.q" for j in ever6.joints] + [f"{j}.tau" for j in ever6.joints]
    ds = import_csv(write_csv(tmp_path / "tau.csv", header, np.column_stack([t, q, tau])), ever6).dataset
    nk = ever6.torque_per_amp()
    np.testing.assert_array_equal(ds.tau, tau)
    np.testing.assert_array_equal(ds.current, tau / nk)
    assert ds.metadata["measured"] == "torque" and ds.metadata["import"]["velocity"] == "derived from positions"


@pytest.mark.parametrize("suffix", ["yaml", "json"])
def test_no_header_with_a_column_map(tmp_path: Path, ever6, suffix: str) -> None:
    t, q, dq, cur = data(ever6.dof, seed=3)
    src = write_csv(tmp_path / "raw.csv", None, np.column_stack([cur, t, q]))  # currents first, time in col n
    n = ever6.dof
    cmap = {"time": n, "joints": {j: {"position": n + 1 + k, "current": k} for k, j in enumerate(ever6.joints)}}
    path = tmp_path / f"cols.{suffix}"
    path.write_text(json.dumps(cmap) if suffix == "json" else
                    "time: %d\njoints:\n" % n + "".join(f"  {j}: {{position: {n + 1 + k}, current: {k}}}\n"
                                                        for k, j in enumerate(ever6.joints)))
    ds = import_csv(src, ever6, CsvOptions(header=False, columns=load_column_map(path))).dataset
    np.testing.assert_array_equal(ds.q, q)
    np.testing.assert_array_equal(ds.current, cur)


def test_joint_map_renames(tmp_path: Path, ever6) -> None:
    log_names = ["shoulder", *ever6.joints[1:]]
    t, q, dq, cur = data(len(log_names), seed=4)
    header = ["t"] + [f"{j}.q" for j in log_names] + [f"{j}.i" for j in log_names]
    src = write_csv(tmp_path / "m.csv", header, np.column_stack([t, q, cur]))
    with pytest.raises(JointMismatchError, match=r"m\.csv: the log lacks joint\(s\) \['l_joint1'\].*--map"):
        import_csv(src, ever6)
    opts = ImportOptions(joint_map=parse_joint_map(["shoulder=l_joint1"]))
    ds = import_csv(src, ever6, options=opts).dataset
    np.testing.assert_array_equal(ds.q, q)
    assert ds.metadata["import"]["joints"]["renamed"] == {"shoulder": "l_joint1"}


def test_joint_problems(tmp_path: Path, ever6) -> None:
    names = [*ever6.joints, "l_joint3", "tool"]  # l_joint3: in the model, not identified
    t, q, dq, cur = data(len(names), seed=5)
    header = ["t"] + [f"{j}.q" for j in names] + [f"{j}.i" for j in names]
    src = write_csv(tmp_path / "j.csv", header, np.column_stack([t, q, cur]))
    res = import_csv(src, ever6)
    assert res.dataset.metadata["import"]["joints"]["ignored_not_identified"] == ["l_joint3"]
    with pytest.raises(JointMismatchError, match=r"j\.csv: the log has joint\(s\) \['tool'\] .*--strict"):
        import_csv(src, ever6, options=ImportOptions(strict=True))
    with pytest.raises(JointMismatchError, match=r"--map names \['nope'\]"):
        import_csv(src, ever6, options=ImportOptions(joint_map={"nope": "l_joint1"}))
    with pytest.raises(InputError, match="LOG_NAME=MODEL_NAME"):
        parse_joint_map(["no_equals_sign"])


def _header_and_rows(ever6, n_rows: int = 20) -> tuple[list[str], np.ndarray]:
    t, q, dq, cur = data(ever6.dof)
    return ["t"] + [f"{j}.q" for j in ever6.joints] + [f"{j}.i" for j in ever6.joints], \
        np.column_stack([t, q, cur])[:n_rows]


@pytest.mark.parametrize(
    ("mutate", "pattern"),
    [
        (lambda text: "", r"bad\.csv: the file is empty \(0 bytes\)"),
        (lambda text: text.splitlines()[0] + "\n", r"bad\.csv: no data rows after the header"),
        (lambda text: text[: text.rindex(",") - 3], r"bad\.csv: truncated at line 21 \(\d+ of 13 fields"),
        (lambda text: text.replace(text.splitlines()[5].split(",")[3], "nan", 1),
         r"bad\.csv line 6: column 'l_joint4\.q' is nan; .*--drop-nonfinite"),
        (lambda text: text.replace(text.splitlines()[7].split(",")[8], "inf", 1),
         r"bad\.csv line 8: column 'l_joint2\.i' is inf"),
        (lambda text: text.replace(text.splitlines()[3].split(",")[2], "1.2.3", 1),
         r"bad\.csv: line 4, column 'l_joint2\.q' is '1\.2\.3', not a number"),
        (lambda text: text.replace(text.splitlines()[9], text.splitlines()[9] + ",7"),
         r"bad\.csv: line 10 has 14 fields, expected 13"),
        (lambda text: "\n".join(line if k != 12 else line.replace(line.split(",")[0], "1.0", 1)
                                for k, line in enumerate(text.splitlines())),
         r"bad\.csv: time goes backwards at line 13"),
        (lambda text: text.replace("l_joint4.i", "l_joint4.current"), r"bad\.csv: no current column for joint\(s\) "
                                                                       r"\['l_joint4'\]"),
    ],
    ids=["empty", "header-only", "truncated", "nan", "inf", "not-a-number", "extra-field", "backwards",
         "missing-column"],
)
def test_bad_csv_gives_one_line_naming_file_and_line(tmp_path: Path, ever6, mutate, pattern: str) -> None:
    header, rows = _header_and_rows(ever6)
    text = write_csv(tmp_path / "ok.csv", header, rows).read_text()
    bad = tmp_path / "bad.csv"
    bad.write_text(mutate(text))
    with pytest.raises(DatasetError, match=pattern) as info:
        import_csv(bad, ever6)
    assert "\n" not in str(info.value)


def test_missing_file_and_bad_column_map(tmp_path: Path, ever6) -> None:
    with pytest.raises(DatasetError, match="no such file"):
        import_csv(tmp_path / "absent.csv", ever6)
    (tmp_path / "c.yaml").write_text("time: 0\njoints: {j1: {position: 1}}\n")
    with pytest.raises(InputError, match="exactly one of current or torque"):
        load_column_map(tmp_path / "c.yaml")
    with pytest.raises(InputError, match="--no-header needs --columns"):
        CsvOptions(header=False)
