"""Runs that several test modules start from, computed once per test session.

The suite's two xdist workers are separate processes, so a session fixture alone would still
compute a run once in each. :func:`shared_run` computes it once in whichever worker asks first,
into a folder both workers see (the session's base temporary folder), under a file lock; the
other worker waits for it and reads the same files. The runs are seeded: whichever worker
computes one, its files are the same.
"""

from __future__ import annotations

import fcntl
import shutil
from collections.abc import Callable
from pathlib import Path

__all__ = ["EVER6_PAPER_FILES", "ever6_paper_run", "shared_run"]

#: What :func:`ever6_paper_run` writes.
EVER6_PAPER_FILES = ("traj.csv", "traj.json", "train.mcap", "val.mcap", "params.json")


def shared_run(root: Path, name: str, make: Callable[[Path], None]) -> Path:
    """The folder ``root / name``, filled by ``make(folder)`` once for all processes sharing ``root``.

    Args:
        root: a folder every worker of the session sees.
        name: the run's folder name.
        make: writes the run into the (empty) folder it is given.

    Returns:
        The folder, complete (a run that failed half-way is started again by the next caller).
    """
    folder, done = root / name, root / f"{name}.done"
    with open(root / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes, or when its process dies
        if not done.exists():
            shutil.rmtree(folder, ignore_errors=True)
            folder.mkdir()
            make(folder)
            done.touch()
    return folder


def _make_ever6_paper_run(folder: Path) -> None:
    from sysid_cli.app import main

    # the paper preset with sysid excite's defaults (5 periods, 24 s)
    assert main(["excite", "ever6", "--preset", "paper", "-o", str(folder / "traj.csv"), "--json"]) == 0
    for name, seed in (("train", "0"), ("val", "1")):  # sysid record's default 100 Hz log
        assert main(["record", "ever6", str(folder / "traj.csv"), "-o", str(folder / f"{name}.mcap"), "-q",
                     "--seed", seed]) == 0
    # validating on val.mcap adds the validation block; the parameters are those of the fit without it
    assert main(["fit", "ever6", str(folder / "train.mcap"), "--validate", str(folder / "val.mcap"),
                 "-o", str(folder / "params.json"), "-q"]) == 0


def ever6_paper_run(root: Path, into: Path) -> Path:
    """The bundled ever6 excited with the paper preset, recorded twice, fitted: copied into ``into``.

    ``traj.csv`` (+ ``traj.json``) from ``sysid excite ever6 --preset paper``; ``train.mcap`` and
    ``val.mcap`` from ``sysid record`` with noise seeds 0 and 1; ``params.json`` from ``sysid fit``
    of train.mcap validated on val.mcap.

    Args:
        root: a folder every worker of the session sees (where the run is computed once).
        into: the calling module's own folder (it may write beside the copies).

    Returns:
        ``into``.
    """
    source = shared_run(root, "ever6_paper", _make_ever6_paper_run)
    for name in EVER6_PAPER_FILES:
        shutil.copy(source / name, into / name)
    return into
