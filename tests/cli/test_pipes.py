"""`sysid import <(cat log.csv)`: a pipe is refused in one line, never half-read (cli + sysid/paths.py)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest


@pytest.mark.skipif(shutil.which("bash") is None or not Path("/dev/fd").exists(), reason="needs bash's <(...)")
def test_a_process_substitution_is_refused_not_read_without_its_header(tmp_path: Path) -> None:
    """Format sniffing read 8 bytes of the pipe, then the CSV reader lost them (the header's start)."""
    log = tmp_path / "log.csv"
    log.write_text("t,l_joint1.q\n0,0\n")
    out = tmp_path / "o.mcap"
    script = f'"{sys.executable}" -m sysid_cli.app import <(cat "{log}") -o "{out}" --robot ever6'
    run = subprocess.run(["bash", "-c", script], capture_output=True, text=True, timeout=60)
    assert run.returncode == 2, run.stderr
    lines = [line for line in run.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "pipe or FIFO" in lines[0] and "regular file" in lines[0], run.stderr
    assert "Traceback" not in run.stderr and not out.exists()
