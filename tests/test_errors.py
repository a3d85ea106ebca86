"""The error hierarchy (sysid/errors.py): every class lives there, the kinds of bad input are
InputErrors, and the readers, maps and limit checks raise the kind that says what failed."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

import sysid.errors as errors
from sysid.errors import (FileFormatError, InputError, JointMismatchError, LimitViolationError, OutputPathError,
                          SysidError, UnitError, UnreachableTargetError)

ROOT = Path(__file__).resolve().parents[1]
KINDS = (FileFormatError, UnitError, JointMismatchError, LimitViolationError, OutputPathError, UnreachableTargetError)


def test_every_kind_is_an_input_error_and_a_value_error():
    """``except InputError`` (and ``except ValueError``) still catch every kind; the CLI's exit code 2 is SysidError's."""
    for cls in KINDS:
        assert issubclass(cls, InputError) and issubclass(cls, ValueError) and issubclass(cls, SysidError), cls
    for name in errors.__all__:
        cls = getattr(errors, name)
        assert issubclass(cls, SysidError) or cls is errors.DatasetWarning, name
    assert issubclass(errors.DatasetWarning, UserWarning)


def test_the_old_homes_hand_out_the_same_classes():
    import sysid.atomic
    import sysid.dataset
    import sysid.kinematics

    assert sysid.atomic.OutputPathError is OutputPathError
    assert sysid.kinematics.UnreachableTargetError is UnreachableTargetError
    assert sysid.dataset.DatasetWarning is errors.DatasetWarning


def test_no_public_exception_or_warning_class_is_defined_outside_errors_py():
    found = []
    for path in sorted((ROOT / "sysid").rglob("*.py")):
        if path.name == "errors.py" and path.parent.name == "sysid":
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ClassDef) and not node.name.startswith("_"):  # private control flow may stay
                bases = [b.id if isinstance(b, ast.Name) else getattr(b, "attr", "") for b in node.bases]
                if any(b.endswith(("Error", "Exception", "Warning")) for b in bases):
                    found.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.name}")
    assert not found, f"define these in sysid/errors.py: {found}"


def test_a_unit_flag_names_a_unit_error():
    from sysid.acquisition.import_csv import CsvOptions

    with pytest.raises(UnitError, match="--time-unit"):
        CsvOptions(time_unit="fortnight")
    with pytest.raises(UnitError, match="--current-unit"):
        CsvOptions(current_unit="kA")


def test_a_malformed_input_file_is_a_file_format_error(tmp_path):
    from sysid.collision import load_environment
    from sysid.estimation import apply_bounds_file, default_bounds

    bounds = default_bounds(("link1.m",), np.array([1.0]))
    (tmp_path / "b.yaml").write_text("[1, 2\n")
    with pytest.raises(FileFormatError, match="cannot parse the bounds file"):
        apply_bounds_file(bounds, tmp_path / "b.yaml")
    with pytest.raises(FileFormatError, match="bounds file not found"):
        apply_bounds_file(bounds, tmp_path / "missing.yaml")
    # found by the long fuzz run: an empty string (or a NaN) where a bound goes raised ValueError
    for text, what in (("'*': ['', 0.0]\n", "two numbers"), ("'*': [0.0, '']\n", "two numbers"),
                       ("'*': [.nan, 1.0]\n", "NaN bound")):
        (tmp_path / "b.yaml").write_text(text)
        with pytest.raises(FileFormatError, match=what):
            apply_bounds_file(bounds, tmp_path / "b.yaml")
    (tmp_path / "env.yaml").write_text("tables: []\n")
    with pytest.raises(FileFormatError, match="environment"):
        load_environment(tmp_path / "env.yaml")


def test_a_joint_map_mapped_twice_is_a_joint_mismatch():
    from sysid.acquisition.import_common import ImportOptions, parse_joint_map

    with pytest.raises(JointMismatchError, match="mapped twice"):
        parse_joint_map(["a=r_joint1", "a=r_joint2"])
    with pytest.raises(JointMismatchError, match="target of several"):
        ImportOptions(joint_map={"a": "r_joint1", "b": "r_joint1"})


def test_a_lock_outside_its_range_is_a_limit_violation(ever6):
    from sysid.model import load_robot

    joint = sorted(ever6.locked)[0]  # a joint the default ever6 locks
    with pytest.raises(LimitViolationError, match="outside its range"):
        load_robot("ever6", locked={joint: 10.0})  # 573 deg


def test_an_unusable_output_path_is_an_output_path_error(tmp_path):
    from sysid.report import write_report

    with pytest.raises(OutputPathError, match="expected a .html file name"):
        write_report(tmp_path, tmp_path / "report.txt")
    with pytest.raises(OutputPathError, match="does not exist"):
        write_report(tmp_path, tmp_path / "no" / "report.html")


def test_a_kind_keeps_the_cli_contract(tmp_path, capsys):
    """A subclass is still one line on stderr and exit code 2."""
    from sysid_cli.app import main

    (tmp_path / "log.csv").write_text("t,a\n0,1\n")
    rc = main(["import", str(tmp_path / "log.csv"), "--robot", "ever6", "--time-unit", "fortnight",
               "-o", str(tmp_path / "run.mcap")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "--time-unit" in err[0]
    assert not (tmp_path / "run.mcap").exists()
