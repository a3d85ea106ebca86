"""Import that notices: implausible values refused before anything is written, stale rows counted."""

from __future__ import annotations

import gzip
import math
from pathlib import Path

import numpy as np
import pytest

from sysid.acquisition.import_common import ImportOptions
from sysid.acquisition.import_checks import stale_positions
from sysid.acquisition.import_csv import CsvOptions, import_csv
from sysid.acquisition.resample import CleanOptions
from sysid.errors import DatasetError, InputError
from sysid.model import load_robot
from tests.acquisition.import_helpers import motion, write_csv

RATE = 1000.0
N = 2000  # 2 s at 1 kHz


def log(path: Path, robot, q: np.ndarray, dq: np.ndarray, t: np.ndarray | None = None) -> Path:
    t = np.arange(len(q)) / RATE if t is None else t
    current = np.sin(np.arange(len(q))[:, None] * 0.01 + np.arange(robot.dof))  # fresh in every row
    header = ["t"] + [f"{j}.{k}" for k in ("q", "dq", "i") for j in robot.joints]
    return write_csv(path, header, np.column_stack([t, q, dq, current]))


def smooth(robot, n: int = N) -> tuple[np.ndarray, np.ndarray]:
    return motion(np.arange(n) / RATE, robot.dof, seed=3)


def test_degrees_in_a_radian_column_names_the_column_row_and_cause(tmp_path: Path, ever6) -> None:
    q, dq = smooth(ever6)
    q[:, 2] = np.degrees(q[:, 2])  # one joint logged in degrees (amplitude 86 deg)
    dq[:, 2] = np.degrees(dq[:, 2])
    with pytest.raises(DatasetError) as info:
        import_csv(log(tmp_path / "deg.csv", ever6, q, dq), ever6)
    message = str(info.value)
    row = int(np.argmax(np.abs(q[:, 2]) > 4 * math.pi)) + 2  # file line: header is line 1
    assert f"column '{ever6.joints[2]}.q'" in message and f"line {row}:" in message
    assert "degrees in a radian column?" in message and "\n" not in message


def test_velocity_in_degrees_per_second_is_refused(tmp_path: Path, ever6) -> None:
    q, dq = smooth(ever6)
    dq[:, 1] = np.degrees(dq[:, 1])  # position in rad, velocity in deg/s
    with pytest.raises(DatasetError, match=rf"column '{ever6.joints[1]}\.dq' is 57\.\d times the derivative .*"
                                           r"degrees/s in a rad/s column\?"):
        import_csv(log(tmp_path / "vel.csv", ever6, q, dq), ever6)


def test_a_jump_over_pi_is_refused(tmp_path: Path, ever6) -> None:
    q, dq = smooth(ever6)
    q[1200:, 0] += 2 * math.pi  # an angle wrapped in the log
    with pytest.raises(DatasetError, match=rf"line 1202: column '{ever6.joints[0]}\.q' jumps by 6\.2\d* rad .*"
                                           r"wrapped at ±π"):
        import_csv(log(tmp_path / "wrap.csv", ever6, q, dq), ever6)


def test_1e300_is_refused(tmp_path: Path, ever6) -> None:
    q, dq = smooth(ever6)
    path = log(tmp_path / "big.csv", ever6, q, dq)
    lines = path.read_text().splitlines()
    fields = lines[501].split(",")
    fields[1 + 2 * ever6.dof + 4] = "1e300"  # a current of joint 5 at data row 501 (file line 502)
    lines[501] = ",".join(fields)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(DatasetError, match=rf"line 502: column '{ever6.joints[4]}\.i' is 1e\+300, beyond ±1e\+06"):
        import_csv(path, ever6)


def test_stale_rows_are_counted_dropped_and_re_interpolated(tmp_path: Path, ever6) -> None:
    q, dq = smooth(ever6)
    rng = np.random.default_rng(7)
    stale_q = np.sort(rng.choice(np.arange(10, N - 10, 3), 60, replace=False))  # position re-sent, rest fresh
    stale_all = np.sort(rng.choice(np.setdiff1d(np.arange(11, N - 10, 3), stale_q), 25, replace=False))
    logged_q, logged_dq = q.copy(), dq.copy()
    logged_q[stale_q] = logged_q[stale_q - 1]
    path = log(tmp_path / "stale.csv", ever6, logged_q, logged_dq)
    lines = path.read_text().splitlines()
    for i in stale_all:  # every value of the previous row under a new stamp
        prev, here = lines[i].split(","), lines[i + 1].split(",")
        lines[i + 1] = ",".join([here[0]] + prev[1:])
    path.write_text("\n".join(lines) + "\n")
    res = import_csv(path, ever6)
    cleaning = res.dataset.metadata["import"]["cleaning"]
    assert cleaning["stale_rows_dropped"] == 25 and cleaning["stale_positions_interpolated"] == 60
    assert cleaning["repeats_dropped"] == 0
    assert "25 stale rows" in res.summary and "interpolated 60 stale positions" in res.summary
    # After the fix the positions are the smooth motion again: a not-a-knot spline through 1 kHz
    # samples of a <= 0.8 Hz sine is exact to ~h^4 max|q''''| ~ 1e-12 * 1.5 (5 rad/s)^4 ~ 1e-9 rad;
    # 1e-7 leaves margin for the wider steps around the dropped rows. A kept stale row errs by
    # |dq| * 1 ms, up to 7.5e-3 rad.
    np.testing.assert_allclose(res.dataset.q, q, rtol=0, atol=1e-7)


def test_an_arm_at_rest_is_not_stale() -> None:
    t = np.arange(100) * 1_000_000
    q = np.zeros((100, 2))
    q[50:, 0] = np.linspace(0, 0.05, 50)
    assert not stale_positions(t, q, np.zeros_like(q)).any()  # repeats with zero velocity: rest
    assert not stale_positions(t, q, None)[:50].any()  # no velocity: the run before the move is rest


def test_csv_gz_is_read_directly(tmp_path: Path, ever6) -> None:
    q, dq = smooth(ever6, 300)
    plain = log(tmp_path / "a.csv", ever6, q, dq)
    packed = tmp_path / "a.csv.gz"
    packed.write_bytes(gzip.compress(plain.read_bytes()))
    a, b = import_csv(plain, ever6).dataset, import_csv(packed, ever6).dataset
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.current, b.current)
    assert b.metadata["original"]["file"] == "a.csv.gz"


def test_sample_index_time_needs_the_rate(tmp_path: Path, ever6) -> None:
    q, dq = smooth(ever6, 300)
    path = log(tmp_path / "idx.csv", ever6, q, dq, t=np.arange(300.0) + 7)  # 7, 8, 9, ...
    with pytest.raises(InputError, match=r"--time-unit samples needs --rate HZ"):
        import_csv(path, ever6, CsvOptions(time_unit="samples"))
    ds = import_csv(path, ever6, CsvOptions(time_unit="samples"),
                    ImportOptions(clean=CleanOptions(rate_hz=RATE))).dataset
    np.testing.assert_array_equal(ds.t, np.arange(300) / RATE)
    np.testing.assert_array_equal(ds.q, q)  # already on the grid: bit for bit


def test_a_joint_without_urdf_position_limits_is_accepted(tmp_path: Path) -> None:
    urdf = tmp_path / "cont.urdf"
    urdf.write_text("""<robot name="c"><link name="base"/>
      <link name="l1"><inertial><mass value="1"/><origin xyz="0.1 0 0"/>
        <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
      <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
        <limit effort="10" velocity="2"/></joint></robot>""")
    motors = tmp_path / "m.yaml"
    motors.write_text("joints:\n  j1: {gear_ratio: 1, torque_constant: 1.0}\n")
    robot = load_robot(urdf, motors=motors)
    assert robot.limits[0].lower == -math.inf and robot.limits[0].upper == math.inf
    q, dq = motion(np.arange(300) / RATE, 1)
    ds = import_csv(log(tmp_path / "c.csv", robot, q, dq), robot).dataset
    assert ds.n_joints == 1 and ds.n_samples == 300


def test_a_constant_column_is_noted(tmp_path: Path, ever6) -> None:
    q, dq = smooth(ever6, 300)
    path = log(tmp_path / "dead.csv", ever6, q, dq)
    lines = path.read_text().splitlines()
    for k in range(1, len(lines)):  # joint 4's current reads 0 throughout: a dead channel
        fields = lines[k].split(",")
        fields[1 + 2 * ever6.dof + 3] = "0"
        lines[k] = ",".join(fields)
    path.write_text("\n".join(lines) + "\n")
    notes = import_csv(path, ever6).notes
    dead = [n for n in notes if "every sample" in n]
    assert len(dead) == 1 and f"'{ever6.joints[3]}.i' is 0 in every sample" in dead[0]
