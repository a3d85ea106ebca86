"""The stage display: one finished line per stage on a pipe, a started-then-finished line on a terminal."""

from __future__ import annotations

import io

import pytest

from sysid.progress import StageProgress


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_pipe_gets_one_line_per_finished_stage_and_no_carriage_return():
    stream = io.StringIO()
    progress = StageProgress(total=2, stream=stream)
    progress.start("a", "first stage")
    progress.finish("note")
    progress.start("b", "second stage")
    progress.finish()
    lines = stream.getvalue().splitlines()
    assert len(lines) == 2 and "\r" not in stream.getvalue()
    assert lines[0].startswith("sysid demo [1/2] first stage: ") and lines[0].endswith("(note)")
    assert [t.name for t in progress.timings] == ["a", "b"] and all(t.seconds >= 0 for t in progress.timings)


def test_terminal_line_starts_with_the_stage_and_ends_with_its_time():
    stream = _Tty()
    progress = StageProgress(total=1, stream=stream)
    progress.start("a", "work")
    assert stream.getvalue() == "sysid demo [1/1] work ... "
    progress.finish()
    assert stream.getvalue().endswith(" s\n") and "\r" not in stream.getvalue()


def test_abort_closes_an_open_terminal_line_and_records_nothing():
    stream = _Tty()
    progress = StageProgress(total=1, stream=stream)
    progress.start("a", "work")
    progress.abort()
    assert stream.getvalue().endswith("failed\n") and progress.timings == []
    with pytest.raises(RuntimeError):
        progress.finish()


def test_silent_progress_still_times_stages():
    progress = StageProgress(total=1, stream=None)
    progress.start("a", "work")
    assert progress.finish().name == "a"
