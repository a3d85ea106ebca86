"""Issue 14, row by row: inputs that gave a traceback, a false success or a wrong hint.

Each test names the row of the issue's table it pins. The reach rows are in test_reach.py, the
killed recording in test_record.py (it needs a subprocess to kill), two demos in
test_demo_report.py (slow), the report and params.json rows in tests/report and tests/export.
Everything runs in-process through :func:`sysid_cli.app.main`, so each case costs milliseconds
unless it computes.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np
import pytest

from sysid_cli.app import main

ROOT = Path(__file__).resolve().parents[2]


def _run(capsys, *args: str) -> tuple[int, str, str]:
    rc = main(list(args))
    out, err = capsys.readouterr()
    return rc, out, err


def _one_line(rc: int, out: str, err: str, *fragments: str) -> None:
    lines = [line for line in err.splitlines() if line.strip() and not line.startswith("sysid: warning:")]
    assert rc == 2 and out == "" and len(lines) == 1 and "Traceback" not in err, (rc, out, err)
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])


@pytest.fixture
def unwritable(tmp_path) -> Path:
    """A folder this process cannot create files in (chmod for users; /sys for root, whom chmod does not stop)."""
    if os.geteuid() != 0:
        folder = tmp_path / "ro"
        folder.mkdir()
        folder.chmod(0o500)
        yield folder
        folder.chmod(0o700)
        return
    import tempfile

    try:
        fd, name = tempfile.mkstemp(dir="/sys")
    except OSError:
        yield Path("/sys")
        return
    os.close(fd)
    os.unlink(name)
    pytest.skip("/sys is writable here: no unwritable folder for root")


def _commands(tmp_path: Path, out: str) -> dict[str, list[str]]:
    """Each writing command with ``-o out`` and inputs that exist (the output check comes first)."""
    log = tmp_path / "in.mcap"
    log.write_bytes(b"\x89MCAP0\r\n")
    params = tmp_path / "params.json"
    params.write_text("{}")
    csv = tmp_path / "in.csv"
    csv.write_text("t,a.q\n0,0\n")
    return {
        "fit": ["fit", "ever6", str(log), "-o", out],
        "export": ["export", str(params), "-o", out],
        "import": ["import", str(csv), "--robot", "ever6", "-o", out],
        "replay": ["replay", "ever6", str(log), "--model", "nominal", "-o", out],
        "scenario": ["scenario", "alpha", "--model", "nominal", "-o", out],
        "record": ["record", "ever6", str(csv), "-o", out],
        "excite": ["excite", "ever6", "-o", out],
        "report": ["report", str(tmp_path), "-o", out],
        "recover": ["recover", str(log), "-o", out],
    }


@pytest.mark.parametrize("command", ["fit", "export", "import", "replay", "scenario", "record", "excite", "report",
                                     "recover"])
def test_output_that_is_a_directory_is_one_line_before_any_work(capsys, tmp_path, monkeypatch, command):
    """Row 1: IsADirectoryError traceback, exit 1; `fit` failed only after the whole computation."""
    import sysid.pipeline.fit_job

    def never(*args, **kwargs):
        raise AssertionError("the fit ran before the output was checked")

    monkeypatch.setattr(sysid.pipeline.fit_job, "run_fit_job", never)
    folder = tmp_path / "out"
    folder.mkdir()
    _one_line(*_run(capsys, *_commands(tmp_path, str(folder))[command]), "is a directory")
    assert list(folder.iterdir()) == []


@pytest.mark.parametrize("command", ["fit", "export", "report", "scenario", "excite"])
def test_output_in_an_unwritable_folder_is_one_line(capsys, tmp_path, unwritable, command):
    """Row 2: OSError Errno 30 traceback, exit 1 (fit, export, report, demo)."""
    _one_line(*_run(capsys, *_commands(tmp_path, str(unwritable / "x.out"))[command]), "cannot write in")


def test_demo_in_an_unwritable_folder_is_one_line(capsys, unwritable):
    _one_line(*_run(capsys, "demo", "-o", str(unwritable / "demo"), "--quick"), "cannot write in")


@pytest.mark.parametrize("command", ["fit", "export", "excite"])
def test_output_in_a_missing_folder_is_one_line(capsys, tmp_path, command):
    _one_line(*_run(capsys, *_commands(tmp_path, str(tmp_path / "no" / "x.out"))[command]), "does not exist")
    assert not (tmp_path / "no").exists()


@pytest.mark.parametrize("seed", range(5))
def test_mcap_magic_then_random_bytes_is_one_line(capsys, tmp_path, seed):
    """Row 3: `fit` on the MCAP magic then random bytes: MemoryError traceback."""
    rng = np.random.default_rng(seed)
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"\x89MCAP0\r\n" + rng.bytes(4096))
    _one_line(*_run(capsys, "fit", "ever6", str(bad), "-o", str(tmp_path / "p.json")), str(bad))
    assert not (tmp_path / "p.json").exists()


@pytest.mark.parametrize("duration, fragment", [("-5", "got -5"), ("1e9", "got 1000000000"), ("0", "got 0"),
                                                ("nan", "got nan"), ("0.001", "0.02..3600")])
def test_scenario_durations_outside_their_range_are_refused(capsys, duration, fragment):
    """Rows 4-5: --duration -5 gave an IndexError; 1e9 ran with no end."""
    _one_line(*_run(capsys, "scenario", "alpha", "--model", "nominal", f"--duration={duration}"), "--duration",
              fragment)


def test_handshake_shorter_than_its_phases_is_refused(capsys):
    _one_line(*_run(capsys, "scenario", "handshake", "--model", "nominal", "--duration", "5"), "11..3600")


def test_excitation_that_cannot_move_is_refused(capsys, tmp_path):
    """Row 7: limits that cannot be met gave a trajectory that does not move, 'limits: ok', exit 0."""
    motors = tmp_path / "stiff.yaml"
    motors.write_text("defaults: {gear_ratio: 100, torque_constant: 0.0369, limits: {velocity: 0.0001, "
                      "acceleration: 0.0001}}\n")
    out = tmp_path / "t.csv"
    rc, stdout, err = _run(capsys, "excite", "ever6", "--preset", "random", "--periods", "1", "--motors", str(motors),
                           "-o", str(out))
    _one_line(rc, stdout, err, "does not excite", "nothing written", "--force")
    assert list(tmp_path.iterdir()) == [motors]
    forced = _run(capsys, "excite", "ever6", "--preset", "random", "--periods", "1", "--motors", str(motors),
                  "-o", str(out), "--force")
    assert forced[0] == 0 and "written despite" in forced[2] and out.is_file()


def test_excitation_verdict_thresholds_leave_the_presets_alone(ever6):
    """The thresholds refuse the issue's case (κ 3.8e7, 0.0 deg) and pass the paper preset (κ 532)."""
    from sysid.excitation import design_excitation
    from sysid.excitation.excite import MAX_CONDITION_NUMBER, excitation_failures

    paper = design_excitation(ever6, "paper", periods=1)
    assert excitation_failures(paper) == [] and paper.quality.condition_number < MAX_CONDITION_NUMBER / 10


def test_a_30_sample_log_names_an_option_that_exists(capsys, tmp_path, ever6):
    """Row 9: '…lower --trim', an option that does not exist."""
    from sysid.dataset import write_dataset
    from sysid.regressor import Regressor

    from tests.helpers import synthetic_dataset

    short = tmp_path / "short.mcap"
    write_dataset(synthetic_dataset(ever6, Regressor(ever6).nominal(), seconds=0.3, seed=1), short)
    rc, out, err = _run(capsys, "fit", "ever6", str(short), "-o", str(tmp_path / "p.json"))
    _one_line(rc, out, err, "--cutoff")
    options = set(re.findall(r"--[a-z-]+", err))
    _run(capsys, "fit", "--help")
    help_text = _run(capsys, "fit", "--help")[1]
    assert options and all(o in help_text for o in options), options


def test_version(capsys):
    """Row CLI: no --version."""
    rc, out, _ = _run(capsys, "--version")
    assert rc == 0 and re.fullmatch(r"sysid \d+\.\d+\.\d+\S*\n", out)


def test_export_defaults_beside_the_params_file():
    """Row CLI: `export` defaulted to params.out in the working folder."""
    from sysid_cli.fit_cmds import default_export_path

    assert default_export_path(Path("run/params.json"), "yaml") == Path("run/params.yaml")
    assert default_export_path(Path("run/params.json"), "urdf") == Path("run/params_identified.urdf")
    assert default_export_path(Path("run/params.json"), "json") == Path("run/params_export.json")  # never the input
    assert default_export_path(Path("p.yaml"), "yaml") == Path("p_export.yaml")


def test_replay_and_scenario_spell_the_model_option_alike(capsys):
    """Row CLI: `replay --nominal` but `scenario --model nominal`."""
    for command in ("replay", "scenario"):
        assert "--model" in _run(capsys, command, "--help")[1]
    assert "--nominal " not in _run(capsys, "replay", "--help")[1]  # the old spelling works, hidden
    _one_line(*_run(capsys, "replay", "ever6", "x.mcap", "--model", "truth"), "--model")


def test_scenario_prints_rounded_figures(capsys):
    """Row CLI: raw dicts and 19.990000000000002."""
    rc, out, _ = _run(capsys, "scenario", "alpha", "--model", "nominal", "--duration", "2")
    assert rc == 0 and "{" not in out and "'" not in out
    assert not re.search(r"\d\.\d{6,}", out), out  # at most 4 significant digits
    assert "duration [s]: 1.99" in out


def test_fit_help_keeps_the_dask_extra(capsys):
    """Row docs: `fit --help` read 'needs the  extra.' (the markup ate [dask])."""
    text = " ".join(_run(capsys, "fit", "--help")[1].replace("│", " ").split())
    assert "[dask]" in text
