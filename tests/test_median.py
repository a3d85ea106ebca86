"""sysid.median: np.median bit for bit (odd and even counts, repeats, infinities, NaN), without numpy.ma."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from sysid.median import median

values = arrays(np.float64, st.integers(1, 40), elements=st.floats(allow_nan=True, allow_infinity=True, width=64))


@settings(max_examples=300, deadline=None)
@given(values)
def test_equals_numpy_median(x: np.ndarray) -> None:
    with np.errstate(invalid="ignore"):  # inf - inf in the mean of two middle infinities: NaN, as numpy
        expected = float(np.median(x))
        got = median(x)
    assert got == expected or (np.isnan(got) and np.isnan(expected)), (x, got, expected)


def test_empty_is_an_error() -> None:
    with pytest.raises(ValueError):
        median(np.array([]))


def test_does_not_import_numpy_ma() -> None:
    code = "import sys, numpy as np; from sysid.median import median; median(np.arange(6.0)); print('numpy.ma' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"  # np.median(np.arange(6.0)) would print True
