"""Trajectory files: ``traj.csv`` (SI samples) and ``traj.json`` beside it, written atomically.

CSV: a header ``t,<joint>.q,<joint>.dq,<joint>.ddq,...`` then one row per sample, SI units
(s, rad, rad/s, rad/s²), 17 significant digits (lossless round trip): the text of
:func:`sysid.model.trajectory_csv.trajectory_csv_text`, read back by
:func:`sysid.model.trajectory_csv.read_trajectory`. JSON: the design's
:meth:`ExcitationResult.metadata` (coefficients, window, peaks against limits, condition
number, D-optimality). Both are written to temporary files in the target folder and renamed
into place only when both are complete, so a failure leaves nothing behind.
"""

from __future__ import annotations

import contextlib
import json
import os
from pathlib import Path

from sysid.errors import LimitViolationError, OutputPathError
from sysid.excitation.design import ExcitationResult
from sysid.atomic import write_temporary
from sysid.jsonable import to_jsonable
from sysid.model.trajectory_csv import trajectory_csv_text

__all__ = ["write_excitation", "json_path_for"]


def _replace_both(temps: list[Path], targets: tuple[Path, Path]) -> None:
    """Rename the two temporaries onto their targets: both are replaced, or neither (the first is
    put back as it was when the second cannot be replaced).

    Raises:
        OSError: a rename failed (its ``filename`` is the target that could not be replaced).
    """
    first, second = targets
    backup = None
    if first.exists():
        backup = first.with_name(f".{first.name}.{os.getpid()}.old")
        try:
            os.link(first, backup)  # the old file kept under a second name while the pair is replaced
        except OSError:
            backup = None
    try:
        os.replace(temps[0], first)
        try:
            os.replace(temps[1], second)
        except OSError as exc:
            if backup is not None:
                os.replace(backup, first)
                backup = None
            else:
                first.unlink()
            raise OSError(exc.errno, exc.strerror, str(second)) from None
    finally:
        if backup is not None:
            with contextlib.suppress(OSError):
                backup.unlink()


def json_path_for(csv_path: str | Path) -> Path:
    """``traj.csv`` -> ``traj.json`` (same folder, same stem)."""
    return Path(csv_path).with_suffix(".json")


def write_excitation(result: ExcitationResult, csv_path: str | Path, force: bool = False) -> tuple[Path, Path]:
    """Write ``traj.csv`` and ``traj.json`` for a design, refusing one that violates a limit.

    Args:
        result: the design.
        csv_path: output CSV path (must end in ``.csv``; its folder must exist).
        force: write even when the trajectory violates a limit.

    Returns:
        The CSV and JSON paths written.

    Raises:
        LimitViolationError: the trajectory violates a limit or collides (its clearance
            check) and ``force`` is False; nothing is written. Its one-line message names the first violation; its ``violations``
            attribute holds one line per violation.
        OutputPathError: the path does not end in ``.csv`` or its folder does not exist.
    """
    csv_path = Path(csv_path)
    if csv_path.suffix.lower() != ".csv":
        raise OutputPathError(f"-o {csv_path}: expected a .csv path (traj.json is written beside it), e.g. -o traj.csv")
    if not csv_path.parent.is_dir():
        raise OutputPathError(f"-o {csv_path}: folder {csv_path.parent} does not exist; create it first")
    if not result.limits.ok and not force:
        lines = result.limits.lines()
        error = LimitViolationError(
            f"trajectory for {result.robot!r} (preset {result.preset}) violates {len(lines)} limit(s), first "
            f"{lines[0]}; nothing written; lower the amplitudes, use --preset optimized or random, or pass --force"
        )
        error.violations = tuple(lines)  # type: ignore[attr-defined]  # one line per violation, for the CLI
        raise error
    collides = result.clearance is not None and result.clearance.collides
    if collides and not force:
        from sysid.collision.clearance import clearance_refusal

        raise clearance_refusal(result.clearance, f"trajectory for {result.robot!r} (preset {result.preset})",
                                "use --preset optimized (it keeps --clearance), move the offsets, or pass --force")
    json_file = json_path_for(csv_path)
    meta = {**result.metadata(), "csv": csv_path.name,
            "forced": bool(force and (not result.limits.ok or collides))}
    temps: list[Path] = []
    try:
        temps.append(write_temporary(csv_path, trajectory_csv_text(result.trajectory)))
        temps.append(write_temporary(json_file, json.dumps(to_jsonable(meta), indent=2) + "\n"))
        _replace_both(temps, (csv_path, json_file))
    except OSError as exc:
        which = exc.filename or csv_path  # _replace_both names the file it could not replace
        raise OutputPathError(f"-o {csv_path}: cannot write {which} ({exc.strerror or exc}); neither file was "
                              "replaced; check the folder's permissions") from None
    finally:
        for temp in temps:
            with contextlib.suppress(OSError):
                temp.unlink()
    return csv_path, json_file
