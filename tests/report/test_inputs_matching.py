"""A run folder with several trajectories: each recording matched to its own by sha256 (sysid/report/inputs.py),
each preset its own colour (sysid/report/fig_excitation.py)."""

from __future__ import annotations

from dataclasses import replace

from sysid.dataset import write_dataset
from sysid.estimation import sha256_of
from sysid.excitation import excite
from sysid.regressor import Regressor
from sysid.report import collect_run
from sysid.report.fig_excitation import preset_colors

from tests.helpers import synthetic_dataset


def test_a_recording_is_matched_to_its_trajectory_by_sha256_not_by_name(ever6, tmp_path):
    excite(ever6, tmp_path / "traj_a.csv", "random", periods=1, rate=50, seed=1)
    excite(ever6, tmp_path / "traj_b.csv", "random", periods=1, rate=50, seed=2)
    ds = synthetic_dataset(ever6, Regressor(ever6).nominal(), seconds=2.0, seed=0)
    # the recording was made from traj_b: its metadata keeps that CSV's sha256 (as sysid record writes it)
    meta = {**ds.metadata, "trajectory": {"source": "elsewhere/renamed.csv", "sha256": sha256_of(tmp_path / "traj_b.csv")}}
    write_dataset(replace(ds, metadata=meta), tmp_path / "run.mcap")
    run = collect_run(tmp_path)
    labels = list(run.excitations)
    assert labels == ["random (traj_b)", "random (traj_a)"]  # both kept, the recorded one first
    first, second = run.excitations.values()
    assert [r.path.name for r in run.recorded_from(first)] == ["run.mcap"] and run.recorded_from(second) == ()


def test_every_preset_gets_its_own_colour():
    colors = preset_colors(["optimized", "random", "paper", "optimized (traj_env)", "random (b)"])
    assert len(set(colors.values())) == 5
    assert colors["optimized"] == "tab:blue" and colors["paper"] == "tab:purple"  # the style's own where free
