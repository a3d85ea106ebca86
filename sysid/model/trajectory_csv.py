"""The one reader and writer of trajectory CSV files (``traj.csv`` of ``sysid excite``).

Format (DESIGN.md, "Trajectory"): one header row, then one row per knot, SI units::

    t,r_joint1.q,r_joint1.dq,r_joint1.ddq,r_joint2.q,...
    0.0,0.1745,0.0,0.0,0.6981,...

Columns may come in any order; every joint needs its ``.q``, ``.dq`` and ``.ddq``. Lines
starting with ``#`` are comments. Every problem with a file is an :class:`InputError` of one
line. :func:`trajectory_csv_text` is the text sysid writes (header ``t`` then ``.q, .dq, .ddq``
per joint, 17 significant digits, so reading gives back the same floats);
:func:`write_trajectory` writes it atomically. :func:`match_robot` checks the joints against
a robot and puts the columns in the robot's order.
"""

from __future__ import annotations

import csv
import os
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from sysid.atomic import atomic_write_text
from sysid.errors import InputError, JointMismatchError
from sysid.model.robot import RobotSpec
from sysid.model.trajectory import Trajectory
from sysid.paths import check_input, max_input_bytes

__all__ = ["BLOCK_KNOTS", "iter_trajectory_blocks", "match_robot", "read_trajectory", "trajectory_csv_text",
           "write_trajectory"]

#: Knots per block of :func:`iter_trajectory_blocks` (41 s of a 100 Hz design; 1.2 MB for 12 joints).
BLOCK_KNOTS = 4096

_KINDS = ("q", "dq", "ddq")


def _open(path: Path):
    """The file opened for streaming, once it is known to be a regular file within the size limit."""
    if not os.path.lexists(path):
        raise InputError(f"{path}: trajectory file not found; give the CSV written by sysid excite")
    check_input(path, what="trajectory", error=InputError)  # never a FIFO or device: stat only
    size, limit = path.stat().st_size, max_input_bytes()
    if size > limit:
        raise InputError(f"trajectory {path}: {size:,} bytes, more than the {limit:,}-byte input limit; give the CSV "
                         "sysid excite writes, or raise SYSID_MAX_INPUT_BYTES")
    try:
        return open(path, newline="", encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"{path}: trajectory file not found; give the CSV written by sysid excite") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot read the trajectory ({exc}); give a readable UTF-8 CSV file") from None


def _columns(path: Path, header: list[str]) -> tuple[list[str], dict[tuple[str, str], int]]:
    """The joints (in the order of their first column) and each (joint, kind)'s column index."""
    if "t" not in header:
        raise InputError(f"{path}: no 't' column in the header {header[:4]}...; expected t,<joint>.q,<joint>.dq,...")
    if len(set(header)) != len(header):
        raise InputError(f"{path}: duplicate column names in the header; name each column once")
    names: list[str] = []
    cols: dict[tuple[str, str], int] = {}
    for k, col in enumerate(header):
        if col == "t":
            continue
        joint, _, kind = col.rpartition(".")
        if not joint or kind not in _KINDS:
            raise InputError(f"{path}: column {col!r} is neither 't' nor '<joint>.q|dq|ddq'; rename or drop it")
        if joint not in names:
            names.append(joint)
        cols[(joint, kind)] = k
    if not names:
        raise InputError(f"{path}: no joint columns; expected <joint>.q, <joint>.dq, <joint>.ddq for every joint")
    for joint in names:
        missing = [f"{joint}.{kind}" for kind in _KINDS if (joint, kind) not in cols]
        if missing:
            raise InputError(f"{path}: missing column(s) {missing}; every joint needs .q, .dq and .ddq")
    return names, cols


def _header(path: Path, rows) -> tuple[list[str], list[str], dict[tuple[str, str], int]]:
    """The header row of ``rows`` (consumed from it), its joints and each (joint, kind)'s column index."""
    first = next(rows, None)
    if first is None:
        raise InputError(f"{path}: empty trajectory file; expected a header t,<joint>.q,<joint>.dq,<joint>.ddq,...")
    header = [h.strip() for h in first]
    names, cols = _columns(path, header)
    return header, names, cols


def _split(blocks: list[np.ndarray], columns: dict[str, list[int]]) -> dict[str, np.ndarray]:
    """Per name, the given columns of the stacked blocks (R, C), read-only; the blocks are
    consumed (emptied) as they are copied, so the values are held about once."""
    rows = sum(len(b) for b in blocks)
    out = {name: np.empty((rows, len(cols))) for name, cols in columns.items()}
    r = 0
    blocks.reverse()
    while blocks:
        b = blocks.pop()
        for name, cols in columns.items():
            out[name][r:r + len(b)] = b[:, cols]
        r += len(b)
    for array in out.values():
        array.setflags(write=False)  # Trajectory keeps a read-only array that owns its data as it is
    return out


def read_trajectory(path: str | os.PathLike[str]) -> Trajectory:
    """Read a trajectory CSV.

    Args:
        path: the CSV file.

    Returns:
        The trajectory, joints in the order of their first column in the file.

    Raises:
        InputError: missing or unreadable file, no header, a column that is not ``t`` or
            ``<joint>.q|dq|ddq``, a joint lacking one of them, non-numeric or non-finite
            values, ragged rows, fewer than two rows, times not strictly increasing.
    """
    path = Path(path)
    with _open(path) as stream:
        rows = (row for row in csv.reader(stream) if row and not row[0].lstrip().startswith("#"))
        try:
            header, names, cols = _header(path, rows)
            blocks = list(_value_blocks(path, rows, len(header), 4096))
        except (OSError, UnicodeDecodeError) as exc:
            raise InputError(f"{path}: cannot read the trajectory ({exc}); give a readable UTF-8 CSV file") from None
    n_rows = sum(len(b) for b in blocks)
    if n_rows < 2:
        raise InputError(f"{path}: {n_rows} data row(s); a trajectory needs at least 2 (sysid excite writes one)")
    for k, b in enumerate(blocks):
        if not np.isfinite(b).all():
            r, c = np.argwhere(~np.isfinite(b))[0]
            line = sum(len(x) for x in blocks[:k]) + r + 2
            raise InputError(f"{path}: non-finite value in column {header[c]!r} at line {line}; repair the trajectory")
    # one copy of the values at a time besides the blocks (a 600 s, 100 Hz, 12-joint file is 18 MB)
    pick = _split(blocks, {"t": [header.index("t")], **{kind: [cols[(j, kind)] for j in names] for kind in _KINDS}})
    t = pick["t"].reshape(-1)  # a view: Trajectory copies it once
    if (np.diff(t) <= 0.0).any():
        r = int(np.argmax(np.diff(t) <= 0.0))
        raise InputError(
            f"{path}: t must be strictly increasing, got {t[r]!r} then {t[r + 1]!r} s at line {r + 3}; sort the rows"
        )
    return Trajectory(t, pick["q"], pick["dq"], pick["ddq"], tuple(names), source=str(path))


def iter_trajectory_blocks(path: str | os.PathLike[str], knots: int = BLOCK_KNOTS) -> Iterator[Trajectory]:
    """A trajectory CSV read block by block: what :func:`read_trajectory` reads, never held whole.

    Every block after the first starts with the previous block's last knot, so each interval
    between two knots lies in exactly one block, and a block's :meth:`Trajectory.sample` inside
    it is the whole trajectory's (the same two knots). The file is checked as
    :func:`read_trajectory` checks it, line numbers counted over the whole file; an error is
    raised when its block is reached (read the file through once before acting on it).

    Args:
        path: the CSV file.
        knots: new knots per block (>= 1); a block holds at most ``knots + 1``.

    Yields:
        Blocks of at least 2 knots, joints in the order of their first column in the file.

    Raises:
        InputError: as :func:`read_trajectory`.
    """
    path = Path(path)
    if int(knots) < 1:
        raise InputError(f"trajectory blocks: expected at least 1 knot per block, got {knots!r}")
    with _open(path) as stream:
        rows = (row for row in csv.reader(stream) if row and not row[0].lstrip().startswith("#"))
        try:
            header, names, cols = _header(path, rows)
            picks = [header.index("t")], *([cols[(j, kind)] for j in names] for kind in _KINDS)
            last, line = None, 2  # the previous block's last row, the file line of the block's first new row
            for block in _value_blocks(path, rows, len(header), int(knots)):
                if not np.isfinite(block).all():
                    r, c = np.argwhere(~np.isfinite(block))[0]
                    raise InputError(f"{path}: non-finite value in column {header[c]!r} at line {line + r}; "
                                     "repair the trajectory")
                values = block if last is None else np.vstack([last, block])
                t = values[:, picks[0][0]]
                bad = np.diff(t) <= 0.0
                if bad.any():
                    r = int(np.argmax(bad))
                    at = line + r - (0 if last is None else 1)
                    raise InputError(f"{path}: t must be strictly increasing, got {t[r]!r} then {t[r + 1]!r} s at "
                                     f"line {at + 1}; sort the rows")
                line += len(block)
                if len(values) < 2:  # a one-row file: read on, the count check below says so
                    last = values[-1]
                    continue
                yield Trajectory(t, *(values[:, p] for p in picks[1:]), tuple(names), source=str(path))
                last = values[-1]
        except (OSError, UnicodeDecodeError) as exc:
            raise InputError(f"{path}: cannot read the trajectory ({exc}); give a readable UTF-8 CSV file") from None
    if last is None or line - 2 < 2:
        raise InputError(f"{path}: {line - 2} data row(s); a trajectory needs at least 2 (sysid excite writes one)")


def _value_blocks(path: Path, rows, width: int, size: int) -> Iterator[np.ndarray]:
    """The data rows as floats, (<= size, width) blocks as they are parsed (no row kept as text)."""
    block, filled = np.empty((size, width)), 0
    for r, row in enumerate(rows):
        if len(row) != width:
            raise InputError(f"{path}: line {r + 2} has {len(row)} fields, the header has {width}; fix the row")
        try:
            block[filled] = [float(x) for x in row]
        except ValueError:
            raise InputError(f"{path}: line {r + 2} holds a non-numeric value; expected numbers in SI units") from None
        filled += 1
        if filled == size:
            yield block
            block, filled = np.empty((size, width)), 0
    if filled:
        yield block[:filled]


def match_robot(trajectory: Trajectory, robot: RobotSpec) -> Trajectory:
    """Check that the trajectory drives exactly the robot's identified joints; reorder.

    Returns:
        The trajectory with columns in ``robot.joints`` order.

    Raises:
        JointMismatchError: joints missing from the trajectory or not identified joints of
            the robot.
    """
    missing = [j for j in robot.joints if j not in trajectory.joints]
    extra = [j for j in trajectory.joints if j not in robot.joints]
    if missing or extra:
        where = trajectory.source or "trajectory"
        what = []
        if missing:
            what.append(f"lacks {missing}")
        if extra:
            what.append(f"has {extra}, not identified joints of {robot.name!r}")
        raise JointMismatchError(
            f"{where}: {' and '.join(what)}; the robot moves {list(robot.joints)} "
            "(choose them with --joints or regenerate the trajectory for this robot)"
        )
    return trajectory.reorder(robot.joints)


def trajectory_csv_text(trajectory: Trajectory) -> str:
    """The CSV text of a trajectory: header ``t, <joint>.q, <joint>.dq, <joint>.ddq ...``, one row per knot.

    Values have 17 significant digits, so :func:`read_trajectory` gives back the same floats.
    """
    header = ["t"] + [f"{j}.{kind}" for j in trajectory.joints for kind in _KINDS]
    data = np.empty((trajectory.n_samples, len(header)))
    data[:, 0] = trajectory.t
    data[:, 1::3], data[:, 2::3], data[:, 3::3] = trajectory.q, trajectory.dq, trajectory.ddq
    if data.size < PARALLEL_VALUES:
        return ",".join(header) + "\n" + _rows_text(data)
    from sysid.threads import fork_map, usable_cores

    # formatting 17-digit floats is most of writing a long 1 kHz design: its blocks on every core
    workers = usable_cores()
    blocks = np.array_split(data, 4 * workers)
    return ",".join(header) + "\n" + "".join(fork_map(_rows_text, blocks, workers))


#: Values above which a trajectory's text is formatted by every usable core (a 12-joint design
#: of 50 s at 1 kHz; below, forking costs more than it saves).
PARALLEL_VALUES = 2_000_000


def _rows_text(block: np.ndarray) -> str:
    """Rows of a (K, columns) block as CSV lines, each value with 17 significant digits."""
    return "".join(",".join(f"{v:.17g}" for v in row) + "\n" for row in block.tolist())


def write_trajectory(path: str | os.PathLike[str], trajectory: Trajectory) -> Path:
    """Write a trajectory CSV atomically (:func:`sysid.atomic.atomic_write_text`).

    Returns:
        The path written.

    Raises:
        OutputPathError: the path cannot be written (a directory, a missing folder, no access).
    """
    return atomic_write_text(path, trajectory_csv_text(trajectory))
