"""sysid/quiet.py: a library's log file kept out of the user's working directory."""

from __future__ import annotations

import os
from pathlib import Path

from sysid.quiet import log_file_kept_out


def test_a_log_file_a_library_writes_is_taken_back_out_and_its_lines_handed_over(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    with log_file_kept_out() as lines:  # what MuJoCo does on a warning (sysid check negdamp.xml wrote one)
        Path("MUJOCO_LOG.TXT").write_text("Sun Dec 21 2026\nWARNING: something\n\n")
    assert not Path("MUJOCO_LOG.TXT").exists() and lines == ["Sun Dec 21 2026", "WARNING: something"]
    Path("MUJOCO_LOG.TXT").write_text("the user's own\n")  # one that was there before: cut back to it
    with log_file_kept_out() as lines:
        with open("MUJOCO_LOG.TXT", "a") as stream:
            stream.write("WARNING: more\n")
    assert Path("MUJOCO_LOG.TXT").read_text() == "the user's own\n" and lines == ["WARNING: more"]
    with log_file_kept_out() as lines:
        pass
    assert lines == [] and os.listdir(tmp_path) == ["MUJOCO_LOG.TXT"]


def test_sysid_check_of_an_mjcf_writes_nothing_in_the_working_directory(tmp_path: Path, monkeypatch) -> None:
    from sysid.model.physical import check_model

    model = tmp_path / "negdamp.xml"
    model.write_text('<mujoco model="m"><worldbody><body name="b1"><joint name="j1" type="hinge" axis="0 0 1" '
                     'damping="-1"/><geom type="sphere" size="0.1" mass="1"/></body></worldbody></mujoco>\n')
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    result = check_model(str(model))
    assert not result.physical and any("damping" in p for p in result.problems)
    assert os.listdir(work) == []
