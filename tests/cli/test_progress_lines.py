"""Progress off a terminal: each long command writes one finished line per stage on stderr, none with -q.

capsys's stderr is not a terminal, so these runs see what a pipe or a log file gets. Every line
must match :data:`sysid.progress.PROGRESS_LINE` (what the fuzz harness filters from error lines).
"""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

import pytest

from sysid.acquisition import sine_trajectory, write_trajectory
from sysid.model import load_robot
from sysid.progress import PROGRESS_LINE
from sysid_cli.app import main

_SECONDS = r"\d+\.\d s"


def _quiet_main(argv: list[str]) -> str:
    """Run ``sysid ARGV`` outside capsys; its stderr."""
    err = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        assert main(argv) == 0
    return err.getvalue()


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    """A 3 s ever6 trajectory, its recording and a fit of it, made with -q (each asserted silent)."""
    root = tmp_path_factory.mktemp("progress")
    write_trajectory(root / "traj.csv", sine_trajectory(load_robot("ever6"), 3.0, rate=100.0))
    assert _quiet_main(["record", "ever6", str(root / "traj.csv"), "-o", str(root / "run.mcap"), "-q"]) == ""
    assert _quiet_main(["fit", "ever6", str(root / "run.mcap"), "-o", str(root / "params.json"), "-q"]) == ""
    return root


def _stage_lines(capsys, argv: list[str], codes: tuple[int, ...] = (0,)) -> list[str]:
    rc = main(argv)
    err = capsys.readouterr().err
    assert rc in codes, err
    return [line for line in err.splitlines() if line.startswith("sysid ") and not line.startswith("sysid: ")]


def test_record_and_fit_write_their_stage_lines(capsys, folder):
    lines = _stage_lines(capsys, ["record", "ever6", str(folder / "traj.csv"), "-o", str(folder / "again.mcap")])
    assert len(lines) == 1 and re.fullmatch(rf"sysid record: simulate traj\.csv into again\.mcap: {_SECONDS}",
                                            lines[0]), lines
    lines = _stage_lines(capsys, ["fit", "ever6", str(folder / "run.mcap"), "-o", str(folder / "again.json")])
    # one line per accumulation pass over run.mcap (the cross-validation's and the fit's), then the whole fit
    assert len(lines) >= 2 and all(re.fullmatch(rf"sysid fit: accumulate run\.mcap: {_SECONDS} \(\d+ windows?\)", x)
                                   for x in lines[:-1]), lines
    assert re.fullmatch(rf"sysid fit: fit again\.json on 1 input\(s\): {_SECONDS}", lines[-1]), lines
    assert all(PROGRESS_LINE.match(x) for x in lines)


@pytest.mark.parametrize("argv, head", [
    (["replay", "ever6", "{run}", "--params", "{params}"], "sysid replay: replay the observer over run.mcap"),
    (["scenario", "alpha", "--model", "truth", "--duration", "0.3"], "sysid scenario: simulate scenario alpha"),
    (["reach", "vsa_torso", "--target", "0.2", "0.1", "-0.05", "--hold", "0.2"],
     "sysid reach: simulate the right arm's reach"),
])
def test_runtime_commands_write_one_stage_line_and_none_with_quiet(capsys, folder, argv, head):
    argv = [a.format(run=folder / "run.mcap", params=folder / "params.json") for a in argv]
    codes = (0, 3)  # a reach this short may miss its settling goal (exit 3): its stage still ran and is reported
    lines = _stage_lines(capsys, argv, codes)
    assert len(lines) == 1 and re.fullmatch(re.escape(head) + rf": {_SECONDS}", lines[0]), lines
    assert PROGRESS_LINE.match(lines[0])
    assert _stage_lines(capsys, [*argv, "-q"], codes) == []
    assert _stage_lines(capsys, [*argv, "--json"], codes) == []  # --json is for scripts: stderr keeps errors only


def test_report_writes_its_stage_line_and_none_with_quiet(capsys, folder, monkeypatch):
    """The HTML itself is tested in test_demo_report; here only the command's stderr (a stand-in writer)."""
    import sysid.report
    from sysid.report import ReportWritten

    def write(run_folder, output, pdf=None):
        Path(output).write_text("<html></html>")
        return ReportWritten(html=Path(output), pdf=None, figure_ids=(), warnings=())

    monkeypatch.setattr(sysid.report, "write_report", write)
    argv = ["report", str(folder), "-o", str(folder / "r.html")]
    lines = _stage_lines(capsys, argv)
    assert len(lines) == 1 and re.fullmatch(rf"sysid report: write r\.html of .*: {_SECONDS}", lines[0]), lines
    assert _stage_lines(capsys, [*argv, "-q"]) == []


def test_a_failed_stage_writes_no_progress_line(capsys, folder):
    """Off a terminal a stage's line is written when it ends, so an error stays the one stderr line."""
    bad = folder / "bad.mcap"
    bad.write_bytes(b"\x89MCAP0\r\n")  # MCAP's magic and nothing else: refused while the replay reads it
    rc = main(["replay", "ever6", str(bad), "--model", "nominal"])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and err.startswith("sysid: error: "), err
