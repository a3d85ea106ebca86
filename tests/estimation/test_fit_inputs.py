"""The fit's inputs (sysid/estimation/fit_inputs.py): given once, of the fitted robot, unchanged while read."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from sysid.errors import InputError, JointMismatchError
from sysid.estimation.fit_inputs import check_recording, snapshot_inputs
from sysid.model import load_robot


@pytest.fixture
def files(tmp_path: Path) -> tuple[Path, Path, Path]:
    a, b, c = (tmp_path / n for n in ("a.mcap", "b.mcap", "c.mcap"))
    a.write_bytes(b"one recording")
    b.write_bytes(b"another recording")
    c.write_bytes(b"one recording")  # a copy of a under another name
    return a, b, c


def test_each_file_once_and_hashed(files) -> None:
    a, b, c = files
    snap = snapshot_inputs([a], [b])
    assert set(snap.sha256) == {a, b} and snap.sha256[a] != snap.sha256[b]
    snap.verify()  # nothing changed: no refusal
    with pytest.raises(InputError, match="given twice"):
        snapshot_inputs([a, a], [])
    with pytest.raises(InputError, match="same bytes as"):
        snapshot_inputs([a, c], [])
    with pytest.raises(InputError, match="--validate .*also a training file"):
        snapshot_inputs([a], [a])
    with pytest.raises(InputError, match="--validate .*same bytes"):
        snapshot_inputs([a, b], [c])


def test_a_file_replaced_after_hashing_is_refused(files) -> None:
    a, b, _ = files
    snap = snapshot_inputs([a, b], [])
    replacement = a.with_name("new.mcap")
    replacement.write_bytes(b"a recording written while the fit ran")
    os.replace(replacement, a)  # a new inode under the old name, as a copy or `mv` makes
    with pytest.raises(InputError, match="changed while it was being fitted"):
        snap.verify()


def test_recordings_of_another_robot_or_other_motors_are_refused() -> None:
    robot = load_robot("ever6")
    check_recording(robot, Path("x.mcap"), {"robot": "ever6"})  # the same robot: accepted
    check_recording(robot, Path("x.mcap"), {})  # no metadata (a log imported by hand): nothing to compare
    with pytest.raises(JointMismatchError, match="'vsa_torso', not 'ever6'.*--allow-other-robot"):
        check_recording(robot, Path("x.mcap"), {"robot": "vsa_torso"})
    motor = robot.motors[0]
    same = {robot.joints[0]: {"gear_ratio": motor.gear_ratio, "torque_constant_NmA": motor.torque_constant}}
    check_recording(robot, Path("x.mcap"), {"robot": "ever6", "motors": same})
    other = {robot.joints[0]: {"gear_ratio": 1.6 * motor.gear_ratio, "torque_constant_NmA": motor.torque_constant}}
    with pytest.raises(JointMismatchError, match=f"{robot.joints[0]}'s gear ratio"):
        check_recording(robot, Path("x.mcap"), {"robot": "ever6", "motors": other})


def test_a_fit_whose_input_is_replaced_mid_fit_writes_nothing(tmp_path: Path) -> None:
    """The issue's probe: the file replaced while the fit reads it (here, after its first block)."""
    from sysid.dataset import iter_dataset_chunks, write_dataset
    from sysid.estimation import FitSettings, identify
    from sysid.regressor.regressor import Regressor
    from tests.helpers import synthetic_dataset

    robot = load_robot("ever6")
    log = tmp_path / "train.mcap"
    write_dataset(synthetic_dataset(robot, Regressor(robot).nominal(), seconds=6.0, seed=2), log)
    other = tmp_path / "other.mcap"
    write_dataset(synthetic_dataset(robot, Regressor(robot).nominal(), seconds=6.0, seed=3), other)

    class Replacing:
        """Reads as the fit does, and replaces the file once it has been read from."""

        def chunks(self, path, n):
            yield from iter_dataset_chunks(path, n)
            if other.exists():
                os.replace(other, log)

        def describe(self, path):
            return {}

    settings = FitSettings(cutoff_hz=10.0, prior=0.001, source=Replacing())
    with pytest.raises(InputError, match="changed while it was being fitted"):
        identify(robot, [log], [], settings)
