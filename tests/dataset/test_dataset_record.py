"""Tests of the Dataset record: validation messages, canonical time, selection and slicing."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sysid.dataset import Dataset, canonical_time, time_to_ns
from sysid.errors import DatasetError, JointMismatchError

NAMES = ("shoulder", "elbow", "wrist")


def make(n_samples: int = 5, names: tuple[str, ...] = NAMES, **overrides: object) -> Dataset:
    rng = np.random.default_rng(7)
    shape = (n_samples, len(names))
    fields: dict[str, object] = {
        "t": np.arange(n_samples) * 0.01,
        "q": rng.normal(size=shape),
        "dq": rng.normal(size=shape),
        "current": rng.normal(size=shape),
        "tau": rng.normal(size=shape),
        "names": names,
        "metadata": {"robot": "ever6"},
    }
    fields.update(overrides)
    return Dataset(**fields)  # type: ignore[arg-type]


def one_line_error(exc_info: pytest.ExceptionInfo[BaseException]) -> str:
    text = str(exc_info.value)
    assert "\n" not in text and text
    return text


def test_valid_dataset_properties() -> None:
    ds = make(11, q_ref=np.zeros((11, 3)))
    assert (ds.n_samples, ds.n_joints) == (11, 3)
    # dt is the median of steps that are 0.01 up to one rounding of k*0.01 to the ns grid.
    assert ds.dt == pytest.approx(0.01, abs=1e-9)
    assert ds.duration == pytest.approx(0.1, abs=1e-9)
    assert ds.channels == ("q", "dq", "current", "tau", "q_ref")
    assert ds.t.dtype == np.float64 and not ds.q.flags.writeable
    assert ds.summary()["joints"] == list(NAMES)


def test_int_and_float32_inputs_become_float64() -> None:
    ds = make(3, q=np.ones((3, 3), dtype=np.int32), dq=np.ones((3, 3), dtype=np.float32))
    assert ds.q.dtype == np.float64 and ds.dq.dtype == np.float64


@pytest.mark.parametrize(
    ("overrides", "needle"),
    [
        ({"q": np.zeros((5, 2))}, "q: expected shape (5, 3)"),
        ({"tau": np.zeros(5)}, "tau: expected shape (5, 3)"),
        ({"current": np.full((5, 3), 1j)}, "expected real float64"),
        ({"q_ref": np.zeros((4, 3))}, "q_ref: expected shape (5, 3)"),
        ({"t": np.array([0.0, 0.1, 0.1, 0.2, 0.3])}, "strictly increasing"),
        ({"t": np.array([0.0, 0.1, 0.05, 0.2, 0.3])}, "t[1]=0.1 then t[2]=0.05"),
        ({"t": np.array([-1.0, 0.1, 0.2, 0.3, 0.4])}, "subtract the start time"),
        ({"t": np.zeros((5, 1))}, "t: expected shape (N,)"),
        ({"names": ("a", "b", "a")}, "duplicates ['a']"),
        ({"names": "abc"}, "sequence of non-empty joint-name strings"),
        ({"metadata": {"x": float("nan")}}, "JSON-serialisable"),
        ({"metadata": {"x": object()}}, "JSON-serialisable"),
        ({"metadata": ["not", "a", "dict"]}, "expected a dict"),
    ],
)
def test_bad_fields_raise_one_line_dataset_error(overrides: dict[str, object], needle: str) -> None:
    with pytest.raises(DatasetError) as exc_info:
        make(5, **overrides)
    assert needle in one_line_error(exc_info)


def test_first_non_finite_value_is_located() -> None:
    q = np.zeros((5, 3))
    q[3, 2] = np.inf
    q[4, 0] = np.nan
    with pytest.raises(DatasetError) as exc_info:
        make(5, q=q)
    assert "row 3, column 2" in one_line_error(exc_info)
    t = np.arange(5) * 0.1
    t[1] = np.nan
    with pytest.raises(DatasetError, match="at row 1;"):
        make(5, t=t)


def test_times_closer_than_a_nanosecond_collapse_and_are_rejected() -> None:
    with pytest.raises(DatasetError, match="1 ns resolution"):
        make(2, t=np.array([1.0, 1.0 + 1e-10]))


def test_metadata_is_json_canonical_copy() -> None:
    meta = {"joints": ("a", "b"), "nested": {"seed": 3}}
    ds = make(2, metadata=meta)
    assert ds.metadata == {"joints": ["a", "b"], "nested": {"seed": 3}}
    meta["nested"]["seed"] = 4  # type: ignore[index]
    assert ds.metadata["nested"]["seed"] == 3
    assert ds.with_metadata(seed=9).metadata == {**ds.metadata, "seed": 9}


def test_select_reorders_and_reports_missing_names() -> None:
    ds = make(4, q_ref=np.arange(12.0).reshape(4, 3))
    sub = ds.select(["wrist", "shoulder"])
    assert sub.names == ("wrist", "shoulder")
    np.testing.assert_array_equal(sub.q, ds.q[:, [2, 0]])
    np.testing.assert_array_equal(sub.q_ref, ds.q_ref[:, [2, 0]])  # type: ignore[index]
    with pytest.raises(JointMismatchError) as exc_info:
        ds.select(["wrist", "hip", "knee"])
    assert "['hip', 'knee']" in one_line_error(exc_info)


def test_slice_time_half_open_window() -> None:
    ds = make(10)
    sub = ds.slice_time(0.02, 0.05)
    np.testing.assert_array_equal(sub.t, ds.t[2:5])
    np.testing.assert_array_equal(sub.tau, ds.tau[2:5])
    assert ds.slice_time(stop=0.015).n_samples == 2
    with pytest.raises(DatasetError, match="widen the window"):
        ds.slice_time(5.0, 6.0)


@settings(max_examples=200, derandomize=True, deadline=None)
@given(st.lists(st.floats(0.0, 2.0**31 - 1.0, allow_nan=False), min_size=1, max_size=20))
def test_canonical_time_is_idempotent_and_matches_integer_ns(values: list[float]) -> None:
    t = np.array(values)
    tc = canonical_time(t)
    # Exact (bitwise) equality: canonical times are fixed points, which is what makes the
    # MCAP round trip (float -> int ns -> float) exact.
    assert canonical_time(tc).tobytes() == tc.tobytes()
    np.testing.assert_array_equal(time_to_ns(tc), time_to_ns(t))


def test_importing_the_dataset_package_loads_no_robot_model() -> None:
    import subprocess
    import sys

    code = "import sys, sysid.dataset; print(sorted(m for m in sys.modules if m.startswith(('sysid.model', 'pinocchio', 'casadi'))))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
