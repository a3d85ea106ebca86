"""Every file a command writes against every input, and sidecars that are not ours (sysid/atomic.py)."""

from __future__ import annotations

from pathlib import Path

import pytest

from sysid.atomic import check_outputs, check_sidecar
from sysid.errors import OutputPathError


def test_no_output_is_an_input_or_another_output(tmp_path: Path) -> None:
    env = tmp_path / "env.json"
    env.write_text("{}")
    check_outputs({"-o": tmp_path / "env.csv", "sidecar": tmp_path / "env2.json", "--plot": None}, inputs=(env, None))
    with pytest.raises(OutputPathError, match="sidecar .*env.json: would overwrite the input"):
        check_outputs({"-o": tmp_path / "env.csv", "sidecar": env}, inputs=(env,))
    with pytest.raises(OutputPathError, match="--plot .*t.json: is also the file of sidecar"):
        check_outputs({"sidecar": tmp_path / "t.json", "--plot": tmp_path / "t.json"})


def test_a_sidecar_that_is_not_a_trajectory_sidecar_is_never_replaced(tmp_path: Path) -> None:
    side = tmp_path / "run.json"
    check_sidecar(side, "sysid.trajectory/1", written_for="-o run.csv")  # absent: fine
    side.write_text('{"schema": "sysid.trajectory/1"}')
    check_sidecar(side, "sysid.trajectory/1", written_for="-o run.csv")  # an earlier trajectory's: replaced
    for other in ('{"schema": "sysid.params/1"}', "not json", "[1, 2]"):
        side.write_text(other)
        with pytest.raises(OutputPathError, match="-o run.csv: its sidecar .*run.json exists and is not"):
            check_sidecar(side, "sysid.trajectory/1", written_for="-o run.csv")
