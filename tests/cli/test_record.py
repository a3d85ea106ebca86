"""`sysid record`: the simulated backend through the CLI, its errors, and a killed recording."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

from sysid.acquisition import sine_trajectory, write_trajectory
from sysid.dataset import read_dataset
from sysid.errors import DatasetWarning
from sysid.model import load_robot
from sysid_cli.app import main
from sysid_cli.record_cmds import Progress


@pytest.fixture(scope="module")
def traj(tmp_path_factory) -> Path:
    """A 4 s ever6 trajectory CSV, knots at 100 Hz."""
    path = tmp_path_factory.mktemp("traj") / "traj.csv"
    return write_trajectory(path, sine_trajectory(load_robot("ever6"), 4.0, rate=100.0))


def _record(capsys, *args: str) -> tuple[int, str, str]:
    rc = main(["record", *args])
    out, err = capsys.readouterr()
    return rc, out, err


def test_record_default_backend(tmp_path, capsys, traj):
    out = tmp_path / "run.mcap"
    rc, stdout, stderr = _record(capsys, "ever6", str(traj), "-o", str(out))
    # off a terminal the progress is one finished stage line (the live line is for terminals)
    assert rc == 0 and re.fullmatch(r"sysid record: simulate traj\.csv into run\.mcap: \d+\.\d s\n", stderr), stderr
    assert f"wrote {out}" in stdout and "401 samples at 100 Hz" in stdout
    ds = read_dataset(out)
    assert ds.n_samples == 401 and ds.metadata["source"] == "sim" and ds.tau_motor_true is not None
    nk = load_robot("ever6").torque_per_amp()
    np.testing.assert_array_equal(ds.tau, ds.current * nk)  # effort = N·K·I, eq. 6
    # the effort differs from the true motor torque by the current noise only (401 samples:
    # RMS within ±3.5 % at 1σ; 15 % is ~4σ)
    rms = np.sqrt(((ds.tau - ds.tau_motor_true) ** 2).mean(axis=0))
    assert np.allclose(rms, ds.metadata["torque_noise_floor_Nm"], rtol=0.15)


def test_json_summary_and_options(tmp_path, capsys, traj):
    out = tmp_path / "fast.mcap"
    rc, stdout, _ = _record(capsys, "ever6", str(traj), "-o", str(out), "--rate", "1000", "--json",
                            "--current-noise", "0.02", "--tau-ext", "step:r_joint2:1.5:1.0", "--seed", "5",
                            "--current-lag-ms", "2", "--noise-color", "0.9")
    assert rc == 0
    summary = json.loads(stdout)
    assert summary["n_samples"] == 4001 and summary["rate_hz"] == 1000.0 and summary["seed"] == 5
    assert "current lag time constant 2 ms" in summary["faults"] and "AR(1)" in summary["faults"]
    ds = read_dataset(out)
    assert ds.metadata["noise"]["current_noise_std_A"] == 0.02
    noise = ds.metadata["noise"]  # the simulated faults, as recorded
    assert noise["current_lag_time_constant_s"] == pytest.approx(2e-3) and noise["noise_color_ar1"] == 0.9
    # 1 kHz driver: dt/2 + a/(1-a) ticks with a = exp(-1/2)
    assert noise["current_lag_delay_s"] == pytest.approx(1e-3 * (0.5 + 1 / (np.exp(0.5) - 1)), rel=1e-12)
    j = ds.names.index("r_joint2")
    assert ds.tau_ext_true[ds.t >= 1.0, j].min() == 1.5 and ds.tau_ext_true[ds.t < 1.0, j].max() == 0.0


def test_seeds(tmp_path, capsys, traj):
    def run(name: str, *extra: str):
        assert _record(capsys, "ever6", str(traj), "-o", str(tmp_path / name), "-q", *extra)[0] == 0
        return read_dataset(tmp_path / name)

    a, b = run("a.mcap", "--seed", "1"), run("b.mcap", "--seed", "1")
    c, d = run("c.mcap", "--seed", "2"), run("d.mcap", "--seed", "1", "--truth-seed", "2")
    for ch in ("t", *a.channels):
        assert np.array_equal(getattr(a, ch), getattr(b, ch)), ch  # same seeds: bit-identical arrays
    assert (tmp_path / "a.mcap").read_bytes() == (tmp_path / "b.mcap").read_bytes()  # and the same file
    assert not np.array_equal(a.current, c.current) and np.array_equal(a.tau_motor_true, c.tau_motor_true)
    assert a.metadata["truth"] == c.metadata["truth"]
    assert a.metadata["truth"]["parameters"]["values"] != d.metadata["truth"]["parameters"]["values"]


def _bad_files(tmp_path: Path, traj: Path) -> dict[str, Path]:
    lines = traj.read_text().splitlines()
    files = {"short": lines[:2], "nan": lines[:5] + [",".join(["nan"] * len(lines[0].split(",")))] + lines[6:10]}
    out = {}
    for name, content in files.items():
        out[name] = tmp_path / f"{name}.csv"
        out[name].write_text("\n".join(content) + "\n")
    return out


@pytest.mark.parametrize(
    ("case", "fragment"),
    [
        ("missing", "not found"),
        ("short", "data row"),
        ("nan", "non-finite"),
        ("joints", "lacks"),
        ("rate_high", "rate"),
        ("rate_odd", "rate"),
        ("rate_zero", "rate"),
        ("tau_ext", "--tau-ext"),
        ("backend", "--backend"),
        ("bad_seed", "seed"),
        ("lag", "--current-lag-ms"),
        ("color", "--noise-color"),
    ],
)
def test_bad_inputs_one_line_exit_2_no_output(tmp_path, capsys, traj, case, fragment):
    bad = _bad_files(tmp_path, traj)
    out = tmp_path / "out" / "run.mcap"
    out.parent.mkdir()
    robot, path, extra = "ever6", str(traj), []
    if case == "missing":
        path = str(tmp_path / "nope.csv")
    elif case in ("short", "nan"):
        path = str(bad[case])
    elif case == "joints":
        robot = "vsa_torso"
    elif case.startswith("rate"):
        extra = ["--rate", {"rate_high": "2000", "rate_odd": "300", "rate_zero": "0"}[case]]
    elif case == "tau_ext":
        extra = ["--tau-ext", "pulse:r_joint1:1"]
    elif case == "backend":
        extra = ["--backend", "ros"]
    elif case == "bad_seed":
        extra = ["--seed", "-4"]
    elif case == "lag":
        extra = ["--current-lag-ms", "-2"]
    elif case == "color":
        extra = ["--noise-color", "1"]
    rc, stdout, stderr = _record(capsys, robot, path, "-o", str(out), *extra)
    assert rc == 2 and stdout == ""
    assert stderr.count("\n") == 1 and stderr.startswith("sysid: error: ") and fragment in stderr
    assert list(out.parent.iterdir()) == []  # no partial output


def test_progress_line(capsys):
    bar = Progress(enabled=True)
    bar(10, 100)
    bar(100, 100)
    bar.close()
    err = capsys.readouterr().err
    assert err.startswith("\rrecording: 10/100") and err.endswith("100/100 samples (100.0 %)\n")


def test_killed_recording_leaves_a_readable_file(tmp_path):
    """SIGKILL mid-run: the .partial file holds every sample up to the last flush."""
    traj = write_trajectory(tmp_path / "long.csv", sine_trajectory(load_robot("ever6"), 60.0, rate=50.0))
    out = tmp_path / "run.mcap"
    partial = tmp_path / "run.mcap.partial"
    proc = subprocess.Popen(
        [sys.executable, "-m", "sysid_cli.app", "record", "ever6", str(traj), "-o", str(out), "--rate", "1000", "-q"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
    )
    try:
        deadline = time.monotonic() + 60.0
        while not (partial.exists() and partial.stat().st_size > 300_000):
            assert proc.poll() is None, proc.stderr.read().decode()
            assert time.monotonic() < deadline, "recording did not start"
            time.sleep(0.02)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stderr.close()
    assert not out.exists()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ds = read_dataset(partial)
    assert any(issubclass(w.category, DatasetWarning) for w in caught)
    assert 250 <= ds.n_samples < 60001  # at least one flush period (0.25 s at 1 kHz), not the whole run
    np.testing.assert_allclose(np.diff(ds.t), 0.001, atol=1e-9)  # contiguous from the start
    assert ds.t[0] == 0.0 and ds.metadata["source"] == "sim"
    # issue 14: `sysid recover` turns it into a complete file that indexed readers open
    before = partial.read_bytes()
    done = subprocess.run([sys.executable, "-m", "sysid_cli.app", "recover", str(partial), "-o", str(out), "--json"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["n_samples"] == ds.n_samples and partial.read_bytes() == before
    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader

    with open(out, "rb") as f:
        summary = make_reader(f).get_summary()  # the seeking reader needs the summary and chunk indexes
    assert summary is not None and summary.statistics.channel_message_counts
    assert set(summary.statistics.channel_message_counts.values()) == {ds.n_samples}
    with AnyReader([out]) as reader:
        assert sum(1 for _ in reader.messages(connections=[c for c in reader.connections
                                                           if c.topic == "/joint_states"])) == ds.n_samples
    np.testing.assert_array_equal(read_dataset(out).q, ds.q)
    # the hint comes first; -o naming a folder then stops the fit before any work (keeps the test cheap)
    fit = subprocess.run([sys.executable, "-m", "sysid_cli.app", "fit", "ever6", str(tmp_path), "-o",
                          str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert fit.returncode == 2 and "is a directory" in fit.stderr
    assert f"{partial} is a killed recording, not fitted; save it with `sysid recover" in fit.stderr
