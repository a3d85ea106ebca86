"""External torque specs: steps, pulses, CSV tables, and their errors."""

from __future__ import annotations

import numpy as np
import pytest

from sysid.acquisition import parse_tau_ext, read_tau_ext_csv
from sysid.errors import InputError, JointMismatchError

JOINTS = ("j1", "j2")


def test_step_pulse_and_file_are_summed(tmp_path):
    path = tmp_path / "ext.csv"
    path.write_text("t,j2\n1.0,0.0\n2.0,4.0\n")
    ext = parse_tau_ext(["step:j1:1.5:0.5", "pulse:j2:-1:0:0.25", str(path)], JOINTS)
    got = ext.sample(np.array([0.0, 0.25, 0.5, 1.5, 2.0, 2.5]))
    assert got[:, 0].tolist() == [0.0, 0.0, 1.5, 1.5, 1.5, 1.5]
    # pulse on [0, 0.25), file interpolated linearly on [1, 2] and zero outside it
    np.testing.assert_allclose(got[:, 1], [-1.0, 0.0, 0.0, 2.0, 4.0, 0.0])
    kinds = [d["kind"] for d in ext.describe()]
    assert kinds == ["step", "pulse", "file"]


def test_no_spec_is_zero():
    ext = parse_tau_ext(None, JOINTS)
    assert ext.is_zero and ext.sample(np.arange(3.0)).shape == (3, 2) and not ext.sample(np.arange(3.0)).any()


@pytest.mark.parametrize(
    "item",
    ["step:j1:1.0", "pulse:j1:1:2", "step:j1:x:1", "step:j1:1:-1", "pulse:j1:1:0:0", "step:j1:inf:0", "missing.csv"],
)
def test_malformed_specs(item):
    with pytest.raises(InputError) as info:
        parse_tau_ext([item], JOINTS)
    assert "\n" not in str(info.value)


def test_unknown_joint():
    with pytest.raises(JointMismatchError, match="nope"):
        parse_tau_ext(["step:nope:1:0"], JOINTS)


@pytest.mark.parametrize(
    "text", ["", "x,j1\n0,1\n", "t,j1\n", "t,j1\n0,a\n", "t,j1\n0,1,2\n", "t,j1\n1,0\n0,0\n", "t,j1\n0,nan\n"]
)
def test_bad_files(tmp_path, text):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(InputError):
        read_tau_ext_csv(path)
