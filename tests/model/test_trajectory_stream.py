"""A trajectory CSV read block by block (sysid/model/trajectory_stream.py, trajectory_csv.iter_trajectory_blocks):
the same knots, checks and samples as the file read whole."""

from __future__ import annotations

import numpy as np
import pytest

from sysid.errors import InputError
from sysid.model.trajectory import Trajectory
from sysid.model.trajectory_csv import iter_trajectory_blocks, read_trajectory, write_trajectory
from sysid.model.trajectory_stream import scan_trajectory


@pytest.fixture(scope="module")
def csv_path(tmp_path_factory):
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.005, 0.015, 203))  # uneven knots: intervals differ from block to block
    q = np.column_stack([np.sin(t), np.cos(2 * t), t**2 / 10])
    dq = np.column_stack([np.cos(t), -2 * np.sin(2 * t), t / 5])
    ddq = np.column_stack([-np.sin(t), -4 * np.cos(2 * t), np.full_like(t, 0.2)])
    return write_trajectory(tmp_path_factory.mktemp("stream") / "traj.csv", Trajectory(t, q, dq, ddq, ("a", "b", "c")))


@pytest.mark.parametrize("knots", [1, 7, 64, 1000])
def test_blocks_share_their_edge_knot_and_hold_the_whole_file(csv_path, knots):
    whole = read_trajectory(csv_path)
    blocks = list(iter_trajectory_blocks(csv_path, knots))
    assert all(b.n_samples <= knots + 1 for b in blocks)
    for before, after in zip(blocks, blocks[1:]):
        assert before.t[-1] == after.t[0] and np.array_equal(before.q[-1], after.q[0])
    for key in ("t", "q", "dq", "ddq"):
        joined = np.concatenate([getattr(blocks[0], key)] + [getattr(b, key)[1:] for b in blocks[1:]])
        assert np.array_equal(joined, getattr(whole, key)), key
    scan = scan_trajectory(csv_path, knots)
    assert (scan.n_samples, scan.t0, scan.t_end) == (whole.n_samples, whole.t[0], whole.t[-1])


def test_the_sampler_gives_the_whole_trajectorys_bits_across_block_edges(csv_path):
    whole = read_trajectory(csv_path)
    sampler = scan_trajectory(csv_path, 16).reorder(("c", "a", "b")).sampler()
    reordered = whole.reorder(("c", "a", "b"))
    times = np.sort(np.concatenate([np.linspace(whole.t[0] - 0.1, whole.t[-1] + 0.1, 1777), whole.t]))  # every knot too
    got = [sampler.sample(chunk) for chunk in np.array_split(times, 37)]
    expected = reordered.sample(times)
    for k in range(3):
        assert np.array_equal(np.vstack([g[k] for g in got]), expected[k])  # bit for bit, not to a tolerance
    with pytest.raises(InputError, match="non-decreasing"):
        sampler.sample(np.array([whole.t[0]]))


@pytest.mark.parametrize("bad,line", [("nan", 120), ("x", 120), ("ragged", 120), ("time", 120)])
def test_a_bad_row_deep_in_the_file_is_refused_with_its_line(csv_path, tmp_path, bad, line):
    rows = csv_path.read_text().splitlines()
    fields = rows[line - 1].split(",")
    if bad == "nan":
        fields[2] = "nan"
    elif bad == "x":
        fields[2] = "x"
    elif bad == "ragged":
        fields = fields[:-1]
    else:
        fields[0] = rows[line - 2].split(",")[0]  # the previous row's time: not increasing
    rows[line - 1] = ",".join(fields)
    path = tmp_path / "bad.csv"
    path.write_text("\n".join(rows) + "\n")
    with pytest.raises(InputError) as whole:
        read_trajectory(path)
    with pytest.raises(InputError) as streamed:
        scan_trajectory(path, 16)
    assert f"line {line}" in str(streamed.value) and str(streamed.value) == str(whole.value)


def test_one_row_is_refused(tmp_path):
    path = tmp_path / "one.csv"
    path.write_text("t,a.q,a.dq,a.ddq\n0,0,0,0\n")
    with pytest.raises(InputError, match="1 data row"):
        scan_trajectory(path)
