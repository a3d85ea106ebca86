"""traj.csv and traj.json (sysid.excitation.io) and the figure (sysid.excitation.plot)."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from sysid.errors import InputError
from sysid.excitation import design_excitation, json_path_for, write_excitation
from sysid.excitation.plot import save_plot
from sysid.model.trajectory_csv import read_trajectory, trajectory_csv_text


@pytest.fixture(scope="module")
def paper(ever6):
    return design_excitation(ever6, "paper", periods=1, rate=100)


def test_csv_round_trip_is_lossless_and_in_si(paper, tmp_path):
    csv, meta_path = write_excitation(paper, tmp_path / "traj.csv")
    assert meta_path == json_path_for(csv) == tmp_path / "traj.json"
    header = csv.read_text().splitlines()[0].split(",")
    assert header[:4] == ["t", "l_joint1.q", "l_joint1.dq", "l_joint1.ddq"] and len(header) == 1 + 3 * 6
    assert csv.read_text() == trajectory_csv_text(paper.trajectory)  # the one writer's text
    back = read_trajectory(csv)
    for name in ("t", "q", "dq", "ddq"):
        np.testing.assert_array_equal(getattr(back, name), getattr(paper.trajectory, name))  # 17 digits: exact
    assert back.q.max() < 2.0  # radians, not degrees
    assert sorted(p.name for p in tmp_path.iterdir()) == ["traj.csv", "traj.json"]  # no temporaries left
    mode = csv.stat().st_mode & 0o777
    assert mode == 0o666 & ~_umask()


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_json_holds_coefficients_window_peaks_and_figures(paper, tmp_path):
    write_excitation(paper, tmp_path / "traj.csv")
    meta = json.loads((tmp_path / "traj.json").read_text())
    assert meta["schema"] == "sysid.trajectory/1" and meta["csv"] == "traj.csv"
    joint = meta["coefficients"]["joints"]["r_joint2"]
    assert joint["a_deg_s"] == pytest.approx([15, -10, 15, 15, -10]) and joint["q0_deg"] == pytest.approx(40)
    assert meta["coefficients"]["omega_f"] == 1.57 and meta["coefficients"]["n_harmonics"] == 5
    window = meta["window"]
    assert window["type"] == "quintic" and window["series_offset_s"] == pytest.approx(paper.timing.series_offset)
    assert set(meta["limits_check"]["peaks"]["r_joint2"]) == {"q_min", "q_max", "dq", "ddq", "tau"}
    assert meta["limits_ok"] is True and meta["forced"] is False
    assert meta["condition_number"] == pytest.approx(paper.quality.condition_number)
    assert meta["log_det_information"] == pytest.approx(paper.quality.log_det)
    assert meta["excitation"]["scaling"] == "base-regressor columns scaled to unit Euclidean norm over the trajectory"


def test_bad_paths_and_files(paper, tmp_path):
    with pytest.raises(InputError, match="expected a .csv path"):
        write_excitation(paper, tmp_path / "traj.txt")
    with pytest.raises(InputError, match="does not exist"):
        write_excitation(paper, tmp_path / "missing" / "traj.csv")
    # reading is sysid.model.trajectory_csv's (tests/model/test_trajectory.py): one reader, InputError
    with pytest.raises(InputError, match="not found"):
        read_trajectory(tmp_path / "nope.csv")


def test_plot_writes_a_png(paper, tmp_path):
    path = save_plot(paper, tmp_path / "traj.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["traj.png"]
    with pytest.raises(InputError, match=".png"):
        save_plot(paper, tmp_path / "traj.jpg")


@pytest.mark.parametrize("existed", [True, False], ids=["old-pair", "new"])
def test_a_sidecar_that_cannot_be_replaced_leaves_both_files_as_they_were(paper, tmp_path, monkeypatch, existed):
    """traj.csv and traj.json are replaced both or neither: the CSV is put back when the JSON fails."""
    from sysid.errors import OutputPathError

    csv, sidecar = tmp_path / "x.csv", tmp_path / "x.json"
    if existed:
        csv.write_text("old csv\n")
        sidecar.write_text("old json\n")
    real = os.replace

    def refuse_the_sidecar(src, dst):
        if str(dst) == str(sidecar):
            raise PermissionError(13, "Permission denied", str(dst))
        return real(src, dst)

    monkeypatch.setattr(os, "replace", refuse_the_sidecar)
    with pytest.raises(OutputPathError, match="cannot write .*x.json.*neither file was replaced"):
        write_excitation(paper, csv)
    monkeypatch.setattr(os, "replace", real)
    if existed:
        assert csv.read_text() == "old csv\n" and sidecar.read_text() == "old json\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == (["x.csv", "x.json"] if existed else [])
