"""The CLI's conventions: -h, typed choices, option panels, one-line summaries, verdicts, aligned tables.

Everything runs in-process through :func:`sysid_cli.app.main`; only the excite and inspect cases
compute anything (a random preset on a UR5, well under a second each).
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from sysid_cli.app import app, main
from tests.export.engines import ERD_ARMS, erd_robots

COMMANDS = sorted(c.name for c in app.registered_commands)


def _run(capsys, *args: str) -> tuple[int, str, str]:
    rc = main(list(args))
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.mark.parametrize("name", COMMANDS)
def test_short_h_is_help_everywhere(capsys, name: str) -> None:
    rc, out, err = _run(capsys, name, "-h")
    assert rc == 0 and out.startswith(f"Usage: sysid {name}") and err == "", (rc, err)


def test_root_summaries_fit_one_line(capsys) -> None:
    """Each command of `sysid --help` on one line, none cut ("Replay the momentum observer (eq.")."""
    rc, out, _ = _run(capsys, "-h")
    listed = out.split("Commands:\n", 1)[1].splitlines()
    rows = [line for line in listed if line.strip()]
    assert rc == 0 and len(rows) == len(COMMANDS), rows  # one line each: no wrapped continuation lines
    for row in rows:
        name, summary = row.split(None, 1)
        assert name in COMMANDS and not summary.endswith("...") and summary.endswith("."), row
        assert "(eq" not in summary, row


@pytest.mark.parametrize("command, option, choices", [
    ("excite", "--preset", "paper|optimized|random"),
    ("fit", "--solver", "active-set|qpoases|osqp|proxqp|daqp|highs"),
    ("fit", "--consistency", "lmi|none"),
    ("fit", "--weighting", "none|wls"),
    ("fit", "--torque-filter", "parallel|direct|none"),
    ("export", "--format", "json|yaml|urdf|mjcf"),
    ("import", "--current-unit", "A|mA"),
    ("reach", "--plan", "cartesian|joint"),
])
def test_choices_are_typed(capsys, command: str, option: str, choices: str) -> None:
    """The help lists the choices (so does shell completion: click's Choice type)."""
    out = _run(capsys, command, "--help")[1]
    assert re.search(rf"{re.escape(option)} <{re.escape(choices)}>", out), out


def test_a_bad_choice_is_one_line_naming_the_choices(capsys) -> None:
    rc, out, err = _run(capsys, "fit", "ever6", "x.mcap", "--solver", "cplex")
    assert rc == 2 and out == "" and len(err.splitlines()) == 1
    assert "'cplex' is not one of" in err and "'qpoases'" in err


def _sections(help_text: str) -> list[str]:
    return re.findall(r"^([A-Z][^\n:]*):$", help_text, flags=re.M)


@pytest.mark.parametrize("command, panels", [
    ("fit", ["Arguments", "Data", "Model", "Preprocessing", "Solver", "Payload and drive gains",
             "Import (how a log maps onto the robot)", "Options"]),
    ("excite", ["Arguments", "Data", "Model", "Trajectory", "Optimizer (--preset optimized)", "Payload", "Options"]),
    ("import", ["Arguments", "Data", "Import (how a log maps onto the robot)", "Options"]),
])
def test_help_groups_options_in_panels(capsys, command: str, panels: list[str]) -> None:
    out = _run(capsys, command, "--help")[1]
    found = _sections(out)
    assert all(p in found for p in panels), found
    assert found[-1] == "Options" and "--json" in out.rsplit("Options:", 1)[1]  # --json and -h close the help


def test_help_has_no_markup_escapes(capsys) -> None:
    out = " ".join(_run(capsys, "fit", "--help")[1].split())
    assert "\\[" not in out and "[dask] extra" in out


def test_fit_help_shows_the_delay_default(capsys) -> None:
    """--delay auto is the default, said in the help with the rule that keeps a delay."""
    from sysid.estimation import FitSettings

    out = " ".join(_run(capsys, "fit", "--help")[1].split())
    delay = out.split("--delay", 1)[1].split(" --", 1)[0]
    assert "[default: auto]" in delay and "every held-out fold" in delay and FitSettings().delay == "auto"


@pytest.mark.parametrize("command", ["fit", "excite", "import", "record", "demo", "bench"])
def test_commands_that_print_progress_take_quiet(capsys, command: str) -> None:
    assert re.search(r"-q, --quiet|--quiet, -q", _run(capsys, command, "--help")[1])


def test_check_ends_with_a_verdict(capsys) -> None:
    rc, out, _ = _run(capsys, "check", "ever6")
    assert rc == 0 and out.splitlines()[-1].startswith("verdict: physical: 13 links")



def test_excite_table_aligns_long_names_and_shows_no_acc_limit_as_dash(capsys, tmp_path: Path) -> None:
    """The UR5 URDF has no acceleration limit: "-" (not "0%"), and its 19-character joint names stay aligned."""
    urdf = erd_robots() / ERD_ARMS["ur5"]
    rc, out, _ = _run(capsys, "excite", str(urdf), "--preset", "random", "-o", str(tmp_path / "t.csv"), "-q")
    lines = out.splitlines()
    at = next(i for i, line in enumerate(lines) if line.startswith("joint "))
    header, rows = lines[at], lines[at + 1: at + 7]
    assert rc == 0 and len(rows) == 6
    # every row ends its columns where the header ends them (right-aligned under pos/vel/acc/torque)
    ends = [m.end() for m in re.finditer(r"\S+", header)][4:8]  # pos vel acc torque
    for row in rows:
        row_ends = [m.end() for m in re.finditer(r"\S+", row)]
        assert row_ends[-4:] == ends, (header, row)
        assert row.split()[-2] == "-", row  # acc: no limit in this URDF


def test_inspect_aligns_long_names(capsys) -> None:
    urdf = erd_robots() / ERD_ARMS["panda"]
    rc, out, _ = _run(capsys, "inspect", str(urdf))
    lines = out.splitlines()
    header, rows = lines[1], [line for line in lines[2:] if line.startswith("panda_")]
    assert rc == 0 and len(rows) >= 7
    ends = [m.end() for m in re.finditer(r"\S+", header)]
    for row in rows:
        row_ends = [m.end() for m in re.finditer(r"\S+", row)]
        # "range [deg]" spans two numbers; from its upper bound on, every column is right-aligned under its header
        assert row_ends[3:] == ends[3:], (header, row)


@pytest.mark.parametrize("words, offered", [
    ("sysid excite ever6 --preset ", ["paper", "optimized", "random"]),
    ("sysid export p.json --format ", ["json", "yaml", "urdf", "mjcf"]),
])
def test_shell_completion_offers_the_choices(capsys, monkeypatch, words: str, offered: list[str]) -> None:
    """`eval "$(_SYSID_COMPLETE=source_bash sysid)"` installs it; bash then asks like this."""
    monkeypatch.setenv("_SYSID_COMPLETE", "complete_bash")
    monkeypatch.setenv("COMP_WORDS", words)
    monkeypatch.setenv("COMP_CWORD", str(len(words.split())))
    rc, out, _ = _run(capsys)
    assert rc == 0 and out.split() == offered
