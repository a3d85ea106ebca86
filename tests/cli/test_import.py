"""`sysid import` (cli/import_cmds.py): CSV and ROS 2 bag to a dataset; bad inputs exit 2 in one line."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from sysid.dataset import read_dataset
from sysid.model import load_robot
from sysid_cli.app import main
from tests.acquisition.import_helpers import T0_NS, motion, write_bag, write_csv
from tests.helpers import assert_one_line_error, run_cli

JOINTS = ("l_joint1", "l_joint2", "l_joint4", "r_joint1", "r_joint2", "r_joint4")  # ever6's identified joints
M = 200


def csv_log(path: Path, names=JOINTS, repeats: int = 0) -> tuple[Path, np.ndarray]:
    """A 100 Hz CSV in degrees and ms with currents in mA, plus ``repeats`` exact duplicate rows.

    Returns:
        The file and its (M, 13) rows without the duplicates.
    """
    rng = np.random.default_rng(0)
    t = np.arange(M) * 10.0
    q, cur = np.degrees(motion(t * 1e-3, len(names))[0]), rng.uniform(-3000, 3000, (M, len(names)))
    rows = np.column_stack([t, q, cur])
    after = np.arange(1, repeats + 1) * 7
    logged = np.insert(rows, after + 1, rows[after], axis=0)  # each repeat right after its original
    header = ["stamp"] + [f"{j}_pos" for j in names] + [f"{j}_cur" for j in names]
    return write_csv(path, header, logged), rows


CSV_FLAGS = ["--time-col", "stamp", "--time-unit", "ms", "--angle-unit", "deg", "--position", "{joint}_pos",
             "--current", "{joint}_cur", "--current-unit", "mA"]


def bag_log(path: Path, names=JOINTS) -> Path:
    rng = np.random.default_rng(1)
    stamps = T0_NS + np.arange(M) * 10_000_000
    q, dq = motion((stamps - T0_NS) * 1e-9, len(names), 1)
    topic = {"names": list(names), "stamp_ns": stamps, "position": q, "velocity": dq,
             "effort": rng.uniform(-2, 2, (M, len(names)))}
    return write_bag(path, {"/arm/joint_states": topic})


def test_csv_import_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    src, rows = csv_log(tmp_path / "log.csv", repeats=5)
    out = tmp_path / "run.mcap"
    assert main(["import", str(src), "-o", str(out), "--robot", "ever6", *CSV_FLAGS, "--json"]) == 0
    captured = capsys.readouterr()
    summary = json.loads(captured.out)
    assert summary["output"] == str(out) and summary["n_samples"] == M and summary["measured"] == "current"
    assert summary["import"]["cleaning"]["repeats_dropped"] == 5
    lines = captured.err.splitlines()
    assert lines[-1].startswith("sysid: imported log.csv: 205 rows -> 200 samples at 100 Hz")
    assert "dropped 5 exact repeats (2.4 %)" in lines[-1]
    ds = read_dataset(out)
    np.testing.assert_array_equal(ds.q, rows[:, 1:7] * (np.pi / 180.0))  # deg -> rad, no interpolation
    np.testing.assert_array_equal(ds.current, rows[:, 7:] * 1e-3)  # mA -> A
    assert np.array_equal(ds.tau, ds.current * load_robot("ever6").torque_per_amp())  # eq. 6, exactly


def test_bag_import_with_map_and_topic(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    names = ("shoulder", *JOINTS[1:], "gripper")
    bag = bag_log(tmp_path / "bag", names)
    out = tmp_path / "run.mcap"
    argv = ["import", str(bag), "-o", str(out), "--robot", "ever6", "--topic", "/arm/joint_states",
            "--effort-unit", "Nm", "--map", "shoulder=l_joint1"]
    assert main(argv) == 0
    captured = capsys.readouterr()
    assert "wrote" in captured.out and "torque measured" in captured.out
    assert "sysid: note: ignored log joint(s) ['gripper']" in captured.err
    ds = read_dataset(out)
    assert ds.names == JOINTS and ds.metadata["measured"] == "torque"
    assert ds.metadata["import"]["joints"]["renamed"] == {"shoulder": "l_joint1"}


def test_console_script_end_to_end(tmp_path: Path) -> None:
    src, _ = csv_log(tmp_path / "log.csv")
    result = run_cli("import", str(src), "-o", str(tmp_path / "run.mcap"), "--robot", "ever6", *CSV_FLAGS)
    assert result.returncode == 0, result.stderr
    assert "sysid: imported log.csv: 200 rows" in result.stderr and (tmp_path / "run.mcap").is_file()
    bad = tmp_path / "cut.csv"
    bad.write_text(src.read_text()[:-25])  # the last line loses its last field(s)
    result = run_cli("import", str(bad), "-o", str(tmp_path / "cut.mcap"), "--robot", "ever6", *CSV_FLAGS)
    assert_one_line_error(result, "cut.csv", "truncated at line 201")
    assert not (tmp_path / "cut.mcap").exists()


def test_a_last_line_without_newline_is_flagged(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    src, _ = csv_log(tmp_path / "log.csv")
    src.write_text(src.read_text()[:-9])  # the last number cut short: undetectable, so it is flagged
    assert main(["import", str(src), "-o", str(tmp_path / "run.mcap"), "--robot", "ever6", *CSV_FLAGS]) == 0
    assert "does not end with a newline: if its last line (line 201) was cut short" in capsys.readouterr().err


def _truncate(path: Path) -> Path:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    return path


def _csv_case(tmp: Path, edit) -> tuple[Path, list[str]]:
    src, _ = csv_log(tmp / "in.csv")
    edit(src)
    return src, CSV_FLAGS


def _bag_case(tmp: Path, names=JOINTS, edit=None) -> tuple[Path, list[str]]:
    bag = bag_log(tmp / "in_bag", names)
    if edit:
        edit(bag)
    return bag, ["--topic", "/arm/joint_states", "--effort-unit", "A"]


def _nan_bag(tmp: Path) -> tuple[Path, list[str]]:
    rng = np.random.default_rng(2)
    effort = rng.normal(size=(M, len(JOINTS)))
    effort[33, 2] = np.inf
    topic = {"names": list(JOINTS), "stamp_ns": T0_NS + np.arange(M) * 10_000_000,
             "position": rng.normal(size=(M, len(JOINTS))), "effort": effort}
    return write_bag(tmp / "in_bag", {"/arm/joint_states": topic}), ["--topic", "/arm/joint_states",
                                                                      "--effort-unit", "A"]


def _backwards(path: Path) -> None:
    lines = path.read_text().splitlines()
    lines[50], lines[51] = lines[51], lines[50]
    path.write_text("\n".join(lines) + "\n")


CASES = {
    "missing-joints": (lambda tmp: _bag_case(tmp, JOINTS[:4]), ["in_bag topic /arm/joint_states", "lacks",
                                                                  "r_joint2", "--map"]),
    "unknown-joints-strict": (lambda tmp: (lambda b, f: (b, [*f, "--strict"]))(*_bag_case(tmp, (*JOINTS, "tool"))),
                              ["in_bag topic /arm/joint_states", "'tool'", "--strict"]),
    "time-backwards": (lambda tmp: _csv_case(tmp, _backwards), ["in.csv", "time goes backwards at line 52"]),
    "nan-inf": (_nan_bag, ["in_bag topic /arm/joint_states message 34", "effort[2] (l_joint4) is inf"]),
    "truncated-csv": (lambda tmp: _csv_case(tmp, lambda p: p.write_text(p.read_text()[:-25])),
                      ["in.csv", "truncated at line 201", "delete that incomplete line"]),
    "truncated-bag": (lambda tmp: _bag_case(tmp, edit=lambda b: _truncate(b / "in_bag.mcap")),
                      ["in_bag.mcap", "truncated", "mcap recover"]),
    "empty-csv": (lambda tmp: _csv_case(tmp, lambda p: p.write_text("")), ["in.csv", "empty (0 bytes)"]),
    "empty-bag": (lambda tmp: _bag_case(tmp, edit=lambda b: (b / "in_bag.mcap").write_bytes(b"")),
                  ["in_bag.mcap", "empty (0 bytes)"]),
    "no-effort-unit": (lambda tmp: (_bag_case(tmp)[0], ["--topic", "/arm/joint_states"]), ["in_bag", "--effort-unit"]),
    "csv-flag-on-bag": (lambda tmp: (lambda b, f: (b, [*f, "--time-unit", "ms"]))(*_bag_case(tmp)),
                        ["--time-unit applies to CSV logs", "in_bag"]),
    "absent-topic": (lambda tmp: (_bag_case(tmp)[0], ["--effort-unit", "A"]),
                     ["in_bag: no topic /joint_states", "/arm/joint_states", "--topic"]),
}


@pytest.mark.parametrize("case", list(CASES))
def test_bad_input_exit_2_one_line_no_output(tmp_path: Path, capsys: pytest.CaptureFixture[str], case: str) -> None:
    make, fragments = CASES[case]
    src, flags = make(tmp_path)
    before = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*"))
    out = tmp_path / "run.mcap"
    assert main(["import", str(src), "-o", str(out), "--robot", "ever6", *flags]) == 2
    captured = capsys.readouterr()
    lines = [line for line in captured.err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("sysid: error: ") and captured.out == "", captured.err
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])
    assert sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*")) == before  # nothing left behind


def test_output_may_not_overwrite_the_input(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    src, _ = csv_log(tmp_path / "log.csv")
    before = src.read_bytes()
    assert main(["import", str(src), "-o", str(src), "--robot", "ever6", *CSV_FLAGS]) == 2
    assert "would overwrite the input" in capsys.readouterr().err and src.read_bytes() == before


def test_help_lists_the_format_flags(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["import", "--help"]) == 0
    out = capsys.readouterr().out
    for flag in ("--time-unit", "--angle-unit", "--columns", "--effort-unit", "--current-from", "--map", "--rate"):
        assert flag in out


def test_degrees_in_a_radian_column_exit_2_naming_the_column(tmp_path: Path,
                                                              capsys: pytest.CaptureFixture[str]) -> None:
    src, _ = csv_log(tmp_path / "deg.csv")  # positions in degrees; flags say radians
    flags = [f for f in CSV_FLAGS if f not in ("--angle-unit", "deg")]
    out = tmp_path / "run.mcap"
    assert main(["import", str(src), "-o", str(out), "--robot", "ever6", *flags]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("sysid: error: ")
    assert "column 'l_joint" in err and "_pos'" in err and "degrees in a radian column?" in err
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["deg.csv"]  # nothing written


def test_mapping_file_gives_the_flags_once(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    src, rows = csv_log(tmp_path / "log.csv")
    mapping = tmp_path / "map.yaml"
    mapping.write_text("time-col: stamp\ntime_unit: ms\nangle-unit: deg\nposition: '{joint}_pos'\n"
                       "current: '{joint}_cur'\ncurrent-unit: mA\n")
    by_flags, by_file = tmp_path / "flags.mcap", tmp_path / "file.mcap"
    assert main(["import", str(src), "-o", str(by_flags), "--robot", "ever6", *CSV_FLAGS]) == 0
    assert main(["import", str(src), "-o", str(by_file), "--robot", "ever6", "--mapping", str(mapping)]) == 0
    a, b = read_dataset(by_flags), read_dataset(by_file)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.current, b.current)
    # A flag overrides the file: milliamps read as amps are 1000x the current, beyond the motors'
    # current limit, and refused as the unit mistake they are (nothing written)
    again = tmp_path / "amps.mcap"
    capsys.readouterr()
    assert main(["import", str(src), "-o", str(again), "--robot", "ever6", "--mapping", str(mapping),
                 "--current-unit", "A"]) == 2
    assert "pass --current-unit mA" in capsys.readouterr().err and not again.exists()
    mapping.write_text("time-col: stamp\nwhatever: 1\n")
    capsys.readouterr()
    assert main(["import", str(src), "-o", str(tmp_path / "x.mcap"), "--robot", "ever6", "--mapping", str(mapping)]) == 2
    assert "unknown key 'whatever'" in capsys.readouterr().err


def test_fit_reads_csv_logs_directly_like_imported_datasets(tmp_path: Path) -> None:
    from sysid.bench.data import SyntheticLog, synthetic_dataset

    robot = load_robot("ever6")
    header = ["t"] + [f"{j}.{k}" for k in ("q", "dq", "i") for j in robot.joints]
    logs = []
    for seed in (0, 1):
        ds = synthetic_dataset(robot, SyntheticLog(6.0, 100.0, seed=seed))
        logs.append(write_csv(tmp_path / f"log{seed}.csv", header, np.column_stack([ds.t, ds.q, ds.dq, ds.current])))
    direct = tmp_path / "direct.json"
    assert main(["fit", "ever6", str(logs[0]), "--validate", str(logs[1]), "-o", str(direct), "--json"]) == 0
    imported = []
    for log in logs:
        imported.append(tmp_path / f"{log.stem}.mcap")
        assert main(["import", str(log), "-o", str(imported[-1]), "--robot", "ever6", "-q"]) == 0
    via = tmp_path / "via.json"
    assert main(["fit", "ever6", str(imported[0]), "--validate", str(imported[1]), "-o", str(via), "--json"]) == 0
    a, b = json.loads(direct.read_text()), json.loads(via.read_text())
    # Same import code, same samples, same fit: the parameters agree exactly.
    assert [p["value"] for p in a["parameters"]] == [p["value"] for p in b["parameters"]]
    assert a["fit"]["inputs"][0]["imported"]["rate_hz"] == 100.0
    assert sorted(p.name for p in tmp_path.iterdir() if p.suffix == ".mcap") == ["log0.mcap", "log1.mcap"]


def test_a_csv_fit_on_two_workers_is_the_fit_on_one(tmp_path: Path) -> None:
    """A CSV fit on two workers is the fit on one: the same parameters, inputs (their import summaries),
    selection and validation records, the validation log imported on the training log's grid."""
    from sysid.bench.data import SyntheticLog, synthetic_dataset

    robot = load_robot("ever6")
    header = ["t"] + [f"{j}.{k}" for k in ("q", "dq", "i") for j in robot.joints]
    logs = []
    for seed, rate in ((0, 100.0), (1, 200.0)):  # the validation log on another grid: imported on the training one
        ds = synthetic_dataset(robot, SyntheticLog(6.0, rate, seed=seed))
        logs.append(write_csv(tmp_path / f"log{seed}.csv", header, np.column_stack([ds.t, ds.q, ds.dq, ds.current])))
    out = {}
    for workers in ("1", "2"):
        out[workers] = tmp_path / f"w{workers}.json"
        assert main(["fit", "ever6", str(logs[0]), "--validate", str(logs[1]), "-o", str(out[workers]),
                     "--workers", workers, "--json"]) == 0
    a, b = (json.loads(out[w].read_text()) for w in ("1", "2"))
    assert [p["value"] for p in a["parameters"]] == [p["value"] for p in b["parameters"]]
    for key in ("inputs", "validation_inputs", "validation", "selection"):
        assert a["fit"][key] == b["fit"][key], key
    assert b["fit"]["inputs"][0]["imported"]["rate_hz"] == b["fit"]["validation_inputs"][0]["imported"]["rate_hz"] == 100.0


def test_fit_reads_a_ros2_bag_directly(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bag = bag_log(tmp_path / "bag")
    out = tmp_path / "params.json"
    assert main(["fit", "ever6", str(bag), "-o", str(out), "--topic", "/arm/joint_states", "--effort-unit", "A",
                 "--json"]) == 0
    params = json.loads(out.read_text())
    assert params["fit"]["inputs"][0]["imported"]["measured"] == "current"
    assert params["fit"]["inputs"][0]["samples_raw"] == M
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bag", "params.json"]  # nothing else written
