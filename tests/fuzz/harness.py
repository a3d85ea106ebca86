"""The fuzz property and its bookkeeping: run the CLI in-process, judge the outcome.

The property (issue 14): a command either exits 0 with valid outputs, or exits 2 with one
error line on stderr and leaves no output (nor a temporary file) behind — never a traceback,
never exit 1. Commands whose result can miss its goal (``reach``) may also exit 3 after
printing their figures. :data:`COUNTS` tallies inputs tried and failures per target;
``tests/fuzz/conftest.py`` prints it at the end of the run.
"""

from __future__ import annotations

import contextlib
import io
import json
import shutil
import traceback
from collections import Counter
from collections.abc import Callable, Sequence
from pathlib import Path

__all__ = ["CORPUS", "COUNTS", "Outcome", "check_cli", "check_library", "fresh", "save_to_corpus"]

CORPUS = Path(__file__).resolve().parent / "corpus"
COUNTS: Counter = Counter()


class Outcome:
    """What one in-process CLI run did."""

    def __init__(self, rc: int, out: str, err: str) -> None:
        self.rc, self.out, self.err = rc, out, err

    def error_lines(self) -> list[str]:
        """stderr without warnings, notes and progress lines (:data:`sysid.progress.PROGRESS_LINE`)."""
        from sysid.progress import PROGRESS_LINE

        return [line for line in self.err.splitlines() if line.strip() and not line.startswith(
            ("sysid: warning:", "sysid: note:")) and not PROGRESS_LINE.match(line)]


def _run(argv: Sequence[str]) -> Outcome:
    from sysid_cli.app import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main(list(argv))
        except BaseException as exc:  # what escapes main() is a traceback for the user
            raise AssertionError(f"sysid {' '.join(argv)}: {type(exc).__name__} escaped main():\n"
                                 f"{traceback.format_exc()}") from exc
    return Outcome(rc, out.getvalue(), err.getvalue())


def check_cli(target: str, argv: Sequence[str], outputs: Sequence[Path] = (),
              valid: Callable[[Path], None] | None = None, goal_exit: bool = False) -> Outcome:
    """Run ``sysid ARGV`` and assert the property; count the input under ``target``."""
    COUNTS[f"{target}: inputs"] += 1
    try:
        result = _run(argv)
        assert "Traceback" not in result.err, result.err
        if result.rc == 0:
            for path in outputs:
                assert path.is_file(), f"exit 0 without {path}"
                if valid is not None:
                    valid(path)
        elif result.rc == 2:
            lines = result.error_lines()
            assert len(lines) == 1 and lines[0].startswith("sysid: error: "), result.err
            for path in outputs:
                assert not path.exists(), f"exit 2 but {path} was written"
        elif not (goal_exit and result.rc == 3 and result.out):
            raise AssertionError(f"exit {result.rc}: {result.err}")
        for path in outputs:
            leftovers = [p.name for p in path.parent.glob(f".{path.name}.*")]
            assert not leftovers, f"temporary files left: {leftovers}"
        COUNTS[f"{target}: exit {result.rc}"] += 1
        return result
    except AssertionError:
        COUNTS[f"{target}: failures"] += 1
        raise


def check_library(target: str, call: Callable[[], object]) -> object | None:
    """Call a parser: a result, or a :class:`sysid.errors.SysidError` (the CLI's one line) — nothing else."""
    from sysid.errors import SysidError

    COUNTS[f"{target}: inputs"] += 1
    try:
        return call()
    except SysidError as exc:
        assert "\n" not in str(exc).strip(), str(exc)
        COUNTS[f"{target}: refused"] += 1
        return None
    except Exception:
        COUNTS[f"{target}: failures"] += 1
        raise


def save_to_corpus(kind: str, name: str, content: bytes | str | list[str]) -> Path:
    """Keep a failing input as a regression case (kind: csv, motors, bounds, mcap, argv)."""
    folder = CORPUS / kind
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    if isinstance(content, list):
        path.write_text(json.dumps(content) + "\n")
    elif isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content)
    return path


def fresh(folder: Path) -> Path:
    """An empty folder (hypothesis reuses a test's tmp_path across examples)."""
    shutil.rmtree(folder, ignore_errors=True)
    folder.mkdir(parents=True)
    return folder
