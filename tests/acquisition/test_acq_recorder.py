"""record_sim: the dataset file, its metadata, and nothing written on bad input."""

from __future__ import annotations

import numpy as np
import pytest

from sysid.acquisition import SimSettings, parse_tau_ext, record_sim, simulate, write_trajectory
from sysid.dataset import read_dataset
from sysid.errors import InputError, JointMismatchError
from sysid.regressor import Regressor


def test_record_writes_the_simulated_dataset(tmp_path, ever6, traj6):
    traj_path = write_trajectory(tmp_path / "traj.csv", traj6)
    from sysid.acquisition import read_trajectory

    traj = read_trajectory(traj_path)
    ext = parse_tau_ext(["pulse:l_joint2:1.0:2.0:0.5"], ever6.joints)
    summary = record_sim(ever6, traj, tmp_path / "run.mcap", SimSettings(seed=3), ext)
    ds = read_dataset(tmp_path / "run.mcap")
    assert summary.n_samples == ds.n_samples == 601 and summary.path == tmp_path / "run.mcap"
    assert not (tmp_path / "run.mcap.partial").exists()
    mem = simulate(ever6, traj, SimSettings(seed=3), ext).dataset
    for ch in mem.channels:  # the file holds exactly the in-memory run
        assert np.array_equal(getattr(ds, ch), getattr(mem, ch)), ch
    meta = ds.metadata
    assert meta["source"] == "sim" and meta["robot"] == "ever6" and meta["joints"] == list(ever6.joints)
    assert meta["sample_time_s"] == pytest.approx(0.01) and meta["seed"] == 3
    assert meta["truth"]["parameters"]["names"] == list(Regressor(ever6).names)
    assert meta["trajectory"]["sha256"] and len(meta["trajectory"]["sha256"]) == 64
    assert set(meta["motors"]["r_joint1"]) >= {"gear_ratio", "torque_constant_NmA", "current_limit_A"}
    assert meta["noise"]["current_noise_std_A"] == 0.025 and meta["noise"]["current_resolution_A"] == 0.001
    assert meta["sim"]["controller"]["kp"]["r_joint1"] > 0 and meta["sim"]["integrator"]["method"] == "rk4"
    assert meta["tau_ext"] == [{"kind": "pulse", "joint": "l_joint2", "amplitude_Nm": 1.0, "t0_s": 2.0, "width_s": 0.5}]
    np.testing.assert_allclose(meta["torque_noise_floor_Nm"], summary.torque_noise_floor)
    assert summary.as_dict()["n_samples"] == 601 and "wrote" in summary.text()


def test_bad_inputs_leave_no_file(tmp_path, ever6, vsa_torso, traj6):
    out = tmp_path / "run.mcap"
    with pytest.raises(JointMismatchError):
        record_sim(vsa_torso, traj6, out)
    with pytest.raises(InputError):
        record_sim(ever6, traj6, tmp_path / "run.txt")
    with pytest.raises(InputError):
        record_sim(ever6, traj6, tmp_path / "missing" / "run.mcap")
    assert list(tmp_path.iterdir()) == []


def test_output_may_not_be_an_input(tmp_path, ever6, traj6):
    path = tmp_path / "ext.mcap"
    path.write_text("t,r_joint1\n0,0\n1,1\n")
    ext = parse_tau_ext([str(path)], ever6.joints)
    with pytest.raises(InputError, match="input file"):
        record_sim(ever6, traj6, path, tau_ext=ext)
    assert path.read_text().startswith("t,r_joint1")


def test_a_design_in_memory_records_what_its_file_records(tmp_path, ever6):
    """record_sim takes the design, the Trajectory or the traj.csv path: the same samples and hash."""
    import hashlib

    from sysid.excitation import excite

    design = excite(ever6, tmp_path / "traj.csv", "random", periods=1, rate=50, omega_f=3.14)  # a 2 s period
    bare = design.trajectory.with_source("")  # a design that never touched a file
    runs = {}
    for label, given in (("design", design), ("trajectory", bare), ("path", tmp_path / "traj.csv")):
        out = tmp_path / f"{label}.mcap"
        record_sim(ever6, given, out, SimSettings(seed=1))
        runs[label] = read_dataset(out)
    file_hash = hashlib.sha256((tmp_path / "traj.csv").read_bytes()).hexdigest()
    for label, ds in runs.items():
        for ch in ds.channels:
            assert np.array_equal(getattr(ds, ch), getattr(runs["path"], ch)), (label, ch)
        # the in-memory trajectory is hashed as the CSV text sysid writes for it: that file's hash
        assert ds.metadata["trajectory"]["sha256"] == file_hash, label
    assert runs["design"].metadata["trajectory"]["source"] == str(tmp_path / "traj.csv")  # excite names its file
    assert runs["trajectory"].metadata["trajectory"]["source"] == ""
    with pytest.raises(InputError, match="expected a trajectory"):
        record_sim(ever6, object(), tmp_path / "x.mcap")


def test_a_file_read_block_by_block_records_what_the_file_read_whole_records(tmp_path, ever6, traj6, monkeypatch):
    """record_sim of a traj.csv path reads it in blocks (here of 50 knots: 24 blocks of the 200 Hz knots); the recording
    is the one of the same trajectory in memory, bit for bit."""
    from sysid.model import trajectory_csv

    path = write_trajectory(tmp_path / "traj.csv", traj6)
    record_sim(ever6, trajectory_csv.read_trajectory(path), tmp_path / "whole.mcap", SimSettings(seed=2))
    monkeypatch.setattr(trajectory_csv, "BLOCK_KNOTS", 50)
    record_sim(ever6, path, tmp_path / "blocks.mcap", SimSettings(seed=2))
    whole, blocks = read_dataset(tmp_path / "whole.mcap"), read_dataset(tmp_path / "blocks.mcap")
    assert whole.n_samples == blocks.n_samples > 500  # 6 s at the 100 Hz log rate
    for ch in whole.channels:
        assert np.array_equal(getattr(whole, ch), getattr(blocks, ch)), ch
    assert whole.metadata["trajectory"] == blocks.metadata["trajectory"]
