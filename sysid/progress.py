"""A stage-by-stage progress display on stderr for long commands (``sysid demo``, ``fit``, ``record`` ...).

One line per stage. On a terminal the line is started when the stage starts and finished
with its wall time when it ends (no carriage returns, so nothing is redrawn); on a pipe or
a file only the finished line is written, so logs hold exactly one line per stage and a
stage that fails writes nothing (the error stays the one ``sysid: error:`` line).

Every such line matches :data:`PROGRESS_LINE`: ``sysid demo [ k/n] LABEL: 1.2 s`` for a
counted pipeline, ``sysid COMMAND: LABEL: 1.2 s`` for one command's stages. Error, warning
and note lines start ``sysid: `` and never match it.
"""

from __future__ import annotations

import re
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import TextIO

__all__ = ["PROGRESS_LINE", "StageProgress", "StageTiming", "command_progress", "say_finding"]

#: What every progress line starts with (a counted ``sysid demo [ k/n] `` or ``sysid COMMAND: ``).
PROGRESS_LINE = re.compile(r"sysid [a-z][a-z-]*(?: \[ *\d+/\d+\]|:) ")


@dataclass(frozen=True)
class StageTiming:
    """One finished stage.

    Attributes:
        name: short machine name (``record_train``).
        label: what the stage did, for people.
        seconds: wall time [s].
    """

    name: str
    label: str
    seconds: float

    def as_dict(self) -> dict:
        """JSON-friendly form."""
        return {"name": self.name, "label": self.label, "seconds": self.seconds}


@dataclass
class StageProgress:
    """Counts stages and prints one line per stage on a stream.

    Args:
        total: number of stages announced (shown as ``[k/total]``).
        stream: where to write (stderr by default); None writes nothing.
        prefix: text before the counter.
        counted: show ``[k/total]``; False writes ``PREFIX: LABEL`` (one command's stages).
    """

    total: int
    stream: TextIO | None = field(default_factory=lambda: sys.stderr)
    prefix: str = "sysid demo"
    counted: bool = True
    timings: list[StageTiming] = field(default_factory=list)
    _index: int = 0
    _open: tuple[str, str, float] | None = None

    @property
    def tty(self) -> bool:
        """Whether the stream is a terminal."""
        isatty = getattr(self.stream, "isatty", None)
        return bool(isatty and isatty())

    def _head(self, label: str) -> str:
        if not self.counted:
            return f"{self.prefix}: {label}"
        width = len(str(self.total))
        return f"{self.prefix} [{self._index:>{width}}/{self.total}] {label}"

    def start(self, name: str, label: str) -> None:
        """Begin a stage (finishes an open one first)."""
        if self._open is not None:
            self.finish()
        self._index += 1
        self._open = (name, label, time.perf_counter())
        if self.stream is not None and self.tty:
            self.stream.write(self._head(label) + " ... ")
            self.stream.flush()

    def finish(self, note: str = "") -> StageTiming:
        """End the open stage; ``note`` (a few words) is appended to its line."""
        if self._open is None:
            raise RuntimeError("StageProgress.finish() without start()")
        name, label, began = self._open
        self._open = None
        timing = StageTiming(name, label, time.perf_counter() - began)
        self.timings.append(timing)
        if self.stream is not None:
            tail = f"{timing.seconds:.1f} s" + (f" ({note})" if note else "")
            self.stream.write(tail + "\n" if self.tty else f"{self._head(label)}: {tail}\n")
            self.stream.flush()
        return timing

    def abort(self) -> None:
        """End an open stage's line after a failure (on a terminal), recording nothing."""
        if self._open is not None and self.stream is not None and self.tty:
            self.stream.write("failed\n")
            self.stream.flush()
        self._open = None

    @contextmanager
    def stage(self, name: str, label: str) -> Iterator[None]:
        """Run the body as one stage: finished when it returns, aborted (no line on a pipe) when it raises."""
        self.start(name, label)
        try:
            yield
        except BaseException:
            self.abort()
            raise
        self.finish()


def command_progress(command: str, quiet: bool = False, stream: TextIO | None = None) -> StageProgress:
    """The stage display of ``sysid COMMAND`` on stderr (silent with ``quiet``).

    Args:
        command: the command's name (``record``), written after ``sysid``.
        quiet: write nothing (``--quiet`` or ``--json``).
        stream: where to write (default: stderr at call time).
    """
    return StageProgress(total=0, stream=None if quiet else (stream or sys.stderr), prefix=f"sysid {command}",
                         counted=False)


def say_finding(line: str, progress: object) -> None:
    """``line`` on stderr when the command shows progress (``progress`` not None): what a choice it made
    found (a fit's cut-off, prior, delay, friction), after a line break on a terminal, where a stage
    line may be in progress."""
    if progress is not None:
        sys.stderr.write(("\n" if sys.stderr.isatty() else "") + line + "\n")
