"""The fit's inputs before and after the fit: each given once, of the fitted robot, unchanged.

Before any pass, :func:`snapshot_inputs` hashes every training and validation file (its stat
taken before and after the hash), refuses a file given twice (by name or by content, in
training or as a ``--validate`` file that is also a training file: it would be "held out"
while fitted on), and checks each recording's metadata against the robot being fitted
(:func:`check_recording`: its robot, and the gear ratio and torque constant its τ = N·K·I was
computed with). After the fit, :meth:`InputSnapshot.verify` refuses a file that was replaced
or rewritten meanwhile, so ``fit.inputs[].sha256`` is the hash of the bytes the fit read.
:func:`dataset_warnings` collects what the readers said on the way (a truncated file), for
params.json's ``fit.warnings``.
"""

from __future__ import annotations

import contextlib
import hashlib
import math
import os
import warnings
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sysid.errors import DatasetWarning, InputError, JointMismatchError

__all__ = ["InputSnapshot", "OTHER_ROBOT_FLAG", "check_recording", "check_recordings", "dataset_warnings",
           "snapshot_inputs"]

#: The fit option that accepts a recording of another robot or made with other motors.
OTHER_ROBOT_FLAG = "--allow-other-robot"
#: Relative difference of gear ratio or torque constant above which two motor specs differ.
MOTOR_RTOL = 1e-6


def _identity(path: Path) -> tuple[int, int, int, int]:
    st = os.stat(path)
    return st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


@dataclass(frozen=True)
class InputSnapshot:
    """The fit's input files as they were when the fit started.

    Attributes:
        sha256: path -> hex sha256 of the file's bytes.
        identity: path -> (device, inode, size, mtime [ns]) when it was hashed.
    """

    sha256: dict[Path, str]
    identity: dict[Path, tuple[int, int, int, int]]

    def __post_init__(self) -> None:
        if set(self.sha256) != set(self.identity):
            raise ValueError("InputSnapshot: every hashed file needs its identity")

    def verify(self) -> None:
        """Refuse a file replaced or rewritten since it was hashed.

        Raises:
            InputError: its device, inode, size or modification time changed (or it is gone).
        """
        for path, before in self.identity.items():
            try:
                now = _identity(path)
            except OSError:
                now = None
            if now != before:
                raise InputError(f"{path}: the file changed while it was being fitted (replaced or rewritten); "
                                 "nothing written; run the fit again on a file nothing else writes")


def snapshot_inputs(train: Sequence[Path], validate: Sequence[Path]) -> InputSnapshot:
    """Hash every input once and refuse one given twice.

    Args:
        train: the training files (directories already expanded).
        validate: the validation files.

    Returns:
        The snapshot (see :class:`InputSnapshot`).

    Raises:
        InputError: a file is given twice, under one name or two, or changes while it is hashed.
    """
    sha: dict[Path, str] = {}
    identity: dict[Path, tuple[int, int, int, int]] = {}
    seen: dict[str, tuple[Path, str]] = {}  # content hash -> first file and its role
    for role, files in (("training", train), ("--validate", validate)):
        for path in files:
            if path in sha:
                digest = sha[path]
            else:
                before = _identity(path)
                digest = _sha256(path)
                if _identity(path) != before:
                    raise InputError(f"{path}: the file changed while it was being read; run the fit again on a "
                                     "file nothing else writes")
                sha[path], identity[path] = digest, before
            if digest in seen:
                first, first_role = seen[digest]
                if role == "--validate" and first_role == "training":
                    same = "is also a training file" if first == path else f"holds the same bytes as {first}"
                    raise InputError(f"--validate {path}: {same}; a held-out file must not be fitted on: validate "
                                     "on another recording")
                same = "is given twice" if first == path else f"holds the same bytes as {first}"
                raise InputError(f"{path}: {same} ({role} files); give each recording once")
            seen[digest] = (path, role)
    return InputSnapshot(sha, identity)


def _differs(a: Any, b: float) -> bool:
    try:
        a = float(a)
    except (TypeError, ValueError):
        return True
    return not (math.isfinite(a) and abs(a - b) <= MOTOR_RTOL * max(abs(a), abs(b)))


def check_recording(robot, path: Path, metadata: dict[str, Any]) -> None:
    """Refuse a recording of another robot, or one whose torque was computed with other motors.

    Args:
        robot: the :class:`sysid.model.RobotSpec` being fitted.
        path: the recording, for the message.
        metadata: its ``sysid`` metadata record (``robot``, ``motors`` per joint).

    Raises:
        JointMismatchError: the metadata names another robot, or a joint's gear ratio or torque
            constant differs from the fitted robot's; the message names the flag that accepts it.
    """
    hint = f"fit it with the robot it was recorded on, or pass {OTHER_ROBOT_FLAG} if that is intended"
    recorded = metadata.get("robot")
    if isinstance(recorded, str) and recorded and recorded != robot.name:
        raise JointMismatchError(f"{path}: recorded on robot {recorded[:80]!r}, not {robot.name!r}; {hint}")
    motors = metadata.get("motors")
    if not isinstance(motors, dict):
        return
    for joint, motor in zip(robot.joints, robot.motors):
        given = motors.get(joint)
        if motor is None or not isinstance(given, dict):
            continue
        for key, ours, what in (("gear_ratio", motor.gear_ratio, "gear ratio"),
                                ("torque_constant_NmA", motor.torque_constant, "torque constant [N·m/A]")):
            if key in given and _differs(given[key], ours):
                raise JointMismatchError(
                    f"{path}: {joint}'s {what} is {str(given[key])[:24]} in the recording, {ours:g} in the fitted "
                    f"robot's motors (its torque N·K·I was computed with other motors); {hint}")


def check_recordings(robot, files: Sequence[Path], read: Callable[[Path, int], Iterator]) -> None:
    """:func:`check_recording` on each file's metadata, read with its first sample.

    Args:
        robot: the robot being fitted.
        files: the recordings.
        read: ``read(path, max_samples)`` yields a file's blocks (:class:`sysid.dataset.Dataset`).
    """
    for path in files:
        blocks = read(path, 1)
        try:
            head = next(blocks, None)
        finally:
            close = getattr(blocks, "close", None)
            if close is not None:
                close()
        if head is not None:
            check_recording(robot, path, dict(head.metadata))


@contextlib.contextmanager
def dataset_warnings() -> Iterator[list[str]]:
    """Collect the distinct :class:`~sysid.errors.DatasetWarning` texts raised inside the block
    (in order), each still shown once, as it is raised; other warnings pass through untouched."""
    said: list[str] = []
    shown = warnings.showwarning

    def show(message, category, filename, lineno, file=None, line=None):  # noqa: ANN001 - the warnings hook
        if issubclass(category, DatasetWarning):
            text = " ".join(str(message).split())
            if text in said:
                return
            said.append(text)
        shown(message, category, filename, lineno, file, line)

    with warnings.catch_warnings():
        warnings.simplefilter("always", DatasetWarning)
        warnings.showwarning = show
        yield said
