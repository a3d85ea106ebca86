"""The stage display: one finished line per stage on a pipe, a started-then-finished line on a terminal."""

from __future__ import annotations

import io

import pytest

from sysid.progress import PROGRESS_LINE, StageProgress, command_progress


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


def test_a_command_stage_is_one_finished_line_on_a_pipe_and_nothing_when_it_fails():
    stream = io.StringIO()
    stages = command_progress("record", stream=stream)
    with stages.stage("record", "simulate traj.csv"):
        pass
    with pytest.raises(ValueError), stages.stage("again", "simulate more"):
        raise ValueError("bad input")
    lines = stream.getvalue().splitlines()
    assert len(lines) == 1 and lines[0].startswith("sysid record: simulate traj.csv: ") and lines[0].endswith(" s")
    assert [t.name for t in stages.timings] == ["record"]


def test_a_failed_command_stage_ends_its_terminal_line():
    stream = _Tty()
    with pytest.raises(KeyboardInterrupt), command_progress("fit", stream=stream).stage("fit", "fit"):
        raise KeyboardInterrupt
    assert stream.getvalue() == "sysid fit: fit ... failed\n"


def test_quiet_command_progress_writes_nothing(capsys):
    with command_progress("reach", quiet=True).stage("reach", "reach"):
        pass
    assert capsys.readouterr().err == ""


@pytest.mark.parametrize("line, progress", [
    ("sysid demo [ 3/15] record train.mcap: 2.0 s", True),
    ("sysid demo [12/15] scenario hug: 4.1 s (met)", True),
    ("sysid record: simulate traj.csv into run.mcap: 1.9 s", True),
    ("sysid fit: accumulate run.mcap: 0.4 s (12 windows)", True),
    ("sysid: error: run.mcap: no /joint_states samples", False),
    ("sysid: warning: implausible: l_link1.m", False),
    ("sysid: note: 3 samples dropped", False),
    ("sysid record", False),
])
def test_progress_line_pattern_tells_progress_from_errors_warnings_and_notes(line, progress):
    assert bool(PROGRESS_LINE.match(line)) is progress
