"""The one Trajectory record (sysid.model.trajectory) and traj.csv (sysid.model.trajectory_csv):
quintic interpolation, validation, CSV round trip and errors, the smooth test trajectory."""

from __future__ import annotations

import numpy as np
import pytest

from sysid.acquisition import sine_trajectory
from sysid.errors import InputError, JointMismatchError
from sysid.model.trajectory import Trajectory, as_trajectory
from sysid.model.trajectory_csv import match_robot, read_trajectory, trajectory_csv_text, write_trajectory


@pytest.fixture(scope="module")
def traj6(ever6) -> Trajectory:
    """6 s smooth multi-sine on ever6's identified joints, knots at 200 Hz, starting at rest."""
    return sine_trajectory(ever6, 6.0, rate=200.0)


def _poly_traj(t: np.ndarray) -> tuple[np.ndarray, ...]:
    c = np.array([0.3, -1.0, 0.5, 0.2, -0.05, 0.01])  # degree 5
    q = np.polyval(c[::-1], t)
    dq = np.polyval(np.polyder(c[::-1]), t)
    ddq = np.polyval(np.polyder(c[::-1], 2), t)
    return q, dq, ddq


def test_quintic_hermite_reproduces_a_quintic_exactly():
    knots = np.array([0.0, 0.3, 1.0, 1.1, 2.0])
    q, dq, ddq = (x[:, None] for x in _poly_traj(knots))
    traj = Trajectory(knots, q, dq, ddq, ("j",))
    t = np.linspace(0.0, 2.0, 301)
    got = traj.sample(t)
    want = _poly_traj(t)
    for g, w in zip(got, want):
        # degree-5 Hermite interpolation is exact for a quintic; 1e-10 absorbs rounding
        # in the Horner evaluation with h^-2 factors on 0.1 s intervals.
        np.testing.assert_allclose(g[:, 0], w, atol=1e-10)


def test_sample_clamps_outside_the_span():
    traj = Trajectory(np.array([0.0, 1.0]), np.array([[0.0], [1.0]]), np.zeros((2, 1)), np.zeros((2, 1)), ("j",))
    q, dq, _ = traj.sample(np.array([-1.0, 2.0]))
    assert q[:, 0].tolist() == [0.0, 1.0] and dq[:, 0].tolist() == [0.0, 0.0]


def test_sine_trajectory_starts_and_ends_at_rest_inside_limits(ever6):
    traj = sine_trajectory(ever6, 8.0, rate=500.0)
    lim = ever6.limit_arrays()
    for row in (0, -1):
        assert np.abs(traj.dq[row]).max() < 1e-12  # exactly at rest: the window and its derivatives vanish
        assert np.abs(traj.ddq[row]).max() < 1e-9
    assert (traj.q >= lim["lower"]).all() and (traj.q <= lim["upper"]).all()
    assert (np.abs(traj.dq) <= lim["velocity"]).all() and (np.abs(traj.ddq) <= lim["acceleration"]).all()
    # dq is the derivative of q: central differences agree to O(h²) = (2 ms)² · |q'''| ~ 1e-4
    mid = (traj.q[2:] - traj.q[:-2]) / (2 / 500.0)
    np.testing.assert_allclose(mid, traj.dq[1:-1], atol=2e-3)
    assert traj.joints == ever6.joints


def test_csv_round_trip_is_exact(tmp_path, traj6):
    path = write_trajectory(tmp_path / "traj.csv", traj6)
    back = read_trajectory(path)
    assert back.joints == traj6.joints
    for key in ("t", "q", "dq", "ddq"):
        assert np.array_equal(getattr(back, key), getattr(traj6, key))  # %.17g round-trips floats
    assert (path.stat().st_mode & 0o777) == 0o666 & ~_umask()  # an ordinary file, not mkstemp's 0600
    assert sorted(p.name for p in tmp_path.iterdir()) == ["traj.csv"]  # the temporary was renamed


def test_csv_longer_than_a_parse_block_round_trips(tmp_path):
    """Rows are parsed into blocks of 4096 (no row kept as text: a 300 s, 1 kHz file held 1.2 GB of
    strings): a file across several blocks reads back every float exactly, in order."""
    t = np.arange(9000) * 1e-3
    q = np.column_stack([np.sin(t), np.cos(3 * t)])
    traj = Trajectory(t, q, np.gradient(q, t, axis=0), np.zeros_like(q), ("a", "b"))
    back = read_trajectory(write_trajectory(tmp_path / "long.csv", traj))
    for key in ("t", "q", "dq", "ddq"):
        assert np.array_equal(getattr(back, key), getattr(traj, key))


def _umask() -> int:
    import os

    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_csv_columns_in_any_order_and_match_robot_reorders(tmp_path, ever6, traj6):
    path = tmp_path / "t.csv"
    cols = ["t"] + [f"{j}.{k}" for k in ("ddq", "q", "dq") for j in reversed(ever6.joints)]
    data = {"t": traj6.t}
    for i, j in enumerate(ever6.joints):
        data[f"{j}.q"], data[f"{j}.dq"], data[f"{j}.ddq"] = traj6.q[:, i], traj6.dq[:, i], traj6.ddq[:, i]
    rows = np.column_stack([data[c] for c in cols])
    path.write_text(",".join(cols) + "\n" + "\n".join(",".join(repr(float(x)) for x in r) for r in rows) + "\n")
    back = match_robot(read_trajectory(path), ever6)
    assert back.joints == ever6.joints and np.array_equal(back.q, traj6.q)


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("", "empty trajectory"),
        ("t,a.q,a.dq,a.ddq\n0,0,0,0\n", "1 data row"),
        ("t,a.q,a.dq\n0,0,0\n1,0,0\n", "missing column"),
        ("t,a.q,a.dq,a.ddq,a.tau\n0,0,0,0,0\n1,0,0,0,0\n", "neither 't'"),
        ("a.q,a.dq,a.ddq\n0,0,0\n1,0,0\n", "no 't' column"),
        ("t,a.q,a.dq,a.ddq\n0,0,0,0\n1,nan,0,0\n", "non-finite"),
        ("t,a.q,a.dq,a.ddq\n0,0,0,0\n1,x,0,0\n", "non-numeric"),
        ("t,a.q,a.dq,a.ddq\n0,0,0,0\n0,0,0,0\n", "strictly increasing"),
        ("t,a.q,a.dq,a.ddq\n0,0,0,0\n1,0,0\n", "fields"),
    ],
)
def test_bad_csv_gives_one_line_input_error(tmp_path, text, fragment):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(InputError) as info:
        read_trajectory(path)
    assert fragment in str(info.value) and "\n" not in str(info.value)


def test_missing_file(tmp_path):
    with pytest.raises(InputError, match="not found"):
        read_trajectory(tmp_path / "none.csv")


def test_match_robot_rejects_other_joints(ever6, vsa_torso, traj6):
    with pytest.raises(JointMismatchError, match="lacks"):
        match_robot(traj6, vsa_torso)
    with pytest.raises(JointMismatchError, match="not identified"):
        match_robot(traj6, ever6.select(joints=ever6.joints[:3]))


def test_csv_text_is_the_documented_format():
    # DESIGN.md "Trajectory": t then <joint>.q, .dq, .ddq per joint, SI, 17 significant digits
    traj = Trajectory(np.array([0.0, 0.1]), np.array([[0.1, -1.0], [0.2, 1 / 3]]), np.zeros((2, 2)),
                      np.array([[1e-20, 0.0], [-0.0, 2.5]]), ("a", "b"))
    assert trajectory_csv_text(traj) == (
        "t,a.q,a.dq,a.ddq,b.q,b.dq,b.ddq\n"
        "0,0.10000000000000001,0,9.9999999999999995e-21,-1,0,0\n"
        "0.10000000000000001,0.20000000000000001,0,-0,0.33333333333333331,0,2.5\n"
    )


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"joints": ("a", "a")}, "unique joint names"),
        ({"joints": ()}, "unique joint names"),
        ({"t": np.array([0.0])}, "at least 2 samples"),
        ({"t": np.array([0.0, 0.0])}, "strictly increasing"),
        ({"t": np.array([0.0, np.inf])}, "strictly increasing"),
        ({"q": np.zeros((2, 2))}, "shape (2, 1)"),
        ({"dq": np.array([[0.0], [np.nan]])}, "non-finite dq at sample 1"),
    ],
)
def test_the_record_refuses_bad_samples_in_one_line(kwargs, fragment):
    args = {"t": np.array([0.0, 1.0]), "q": np.zeros((2, 1)), "dq": np.zeros((2, 1)), "ddq": np.zeros((2, 1)),
            "joints": ("a",), **kwargs}
    with pytest.raises(InputError) as info:
        Trajectory(**args)
    assert fragment in str(info.value) and "\n" not in str(info.value)


def test_the_record_is_frozen_and_copies_its_arrays():
    q = np.zeros((2, 1))
    traj = Trajectory(np.array([0.0, 1.0]), q, q, q, ("a",))
    q[0, 0] = 5.0  # the caller's array changes; the record does not
    assert traj.q[0, 0] == 0.0 and not traj.q.flags.writeable
    with pytest.raises(AttributeError):
        traj.joints = ("b",)  # type: ignore[misc]


def test_as_trajectory_takes_the_record_a_design_or_a_path(tmp_path, traj6):
    class Design:  # what an excitation design offers: a .trajectory
        trajectory = traj6

    path = write_trajectory(tmp_path / "traj.csv", traj6)
    assert as_trajectory(traj6) is traj6 and as_trajectory(Design()) is traj6
    for given in (path, str(path)):
        back = as_trajectory(given)
        assert back.source == str(path) and np.array_equal(back.q, traj6.q)
    with pytest.raises(InputError, match="expected a trajectory"):
        as_trajectory(42)


def test_writing_into_a_missing_folder_is_one_line(tmp_path, traj6):
    from sysid.atomic import OutputPathError

    with pytest.raises(OutputPathError, match="does not exist"):
        write_trajectory(tmp_path / "no" / "traj.csv", traj6)
    assert not (tmp_path / "no").exists()


def test_arrays_are_kept_once_and_never_shared_with_a_writer(tmp_path, traj6):
    # a read-only array owning its data (what read_trajectory builds) is kept as it is: the file's
    # values are held once; a writeable one is copied, so the caller's later writes cannot reach it
    path = write_trajectory(tmp_path / "traj.csv", traj6)
    loaded = read_trajectory(path)
    again = Trajectory(loaded.t, loaded.q, loaded.dq, loaded.ddq, loaded.joints)
    assert again.q is loaded.q and not loaded.q.flags.writeable
    assert np.array_equal(loaded.q, traj6.q) and np.array_equal(loaded.t, traj6.t)
    q = np.array(traj6.q)
    mine = Trajectory(traj6.t, q, traj6.dq, traj6.ddq, traj6.joints)
    q[0, 0] += 1.0
    assert mine.q[0, 0] == traj6.q[0, 0]
    assert loaded.reorder(loaded.joints) is loaded
