"""The compiled regressor kernel: built, cached, checked, and optional."""

from __future__ import annotations


import numpy as np
import pytest

import sysid.regressor.kernel as kernel_mod
from sysid.errors import InputError, ModelError
from sysid.model import load_robot
from sysid.regressor import FrictionModel, Regressor
from sysid.regressor.base import random_states

needs_cc = pytest.mark.skipif(kernel_mod._compiler() is None, reason="no C compiler")


@pytest.fixture()
def fresh(monkeypatch, tmp_path):
    """An empty kernel cache folder and no kernel loaded in this process."""
    monkeypatch.setenv("SYSID_CACHE_DIR", str(tmp_path / "kernels"))
    monkeypatch.setattr(kernel_mod, "_LOADED", {})
    return tmp_path / "kernels"


@needs_cc
def test_kernel_is_built_once_and_cached_on_disk(fresh):
    robot = load_robot("ever6", joints=[])
    reg = Regressor(robot, FrictionModel.uniform(robot.joints, ("fv", "fc", "fo", "Ia"), coulomb_eps=0.0))
    kernel = kernel_mod.compiled_kernel(reg, required=True)
    assert kernel.path.parent == fresh and len(list(fresh.glob("*.so"))) == 1
    q, dq, ddq = random_states(reg, 500, seed=2)
    want = reg.compact(q, dq, ddq, backend="pinocchio")
    got = reg.compact(q, dq, ddq, backend="compiled")
    # same algebra as pinocchio, other operation order: measured ~3e-16 relative
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-13 * np.max(np.abs(want)))
    kernel_mod._LOADED.clear()  # a new process: loads the cached library instead of compiling
    again = kernel_mod.compiled_kernel(reg, required=True)
    assert again.path == kernel.path and len(list(fresh.glob("*.so"))) == 1


def test_without_a_compiler_auto_falls_back_and_compiled_is_one_line_error(fresh, monkeypatch):
    monkeypatch.setattr(kernel_mod, "_compiler", lambda: None)
    reg = Regressor(load_robot("ever6"))
    q, dq, ddq = random_states(reg, 20, seed=1)
    z = reg.compact(q, dq, ddq)  # auto: pinocchio
    assert np.array_equal(z, reg.compact(q, dq, ddq, backend="pinocchio"))
    with pytest.raises(ModelError, match="no C compiler") as info:
        reg.compact(q, dq, ddq, backend="compiled")
    assert "\n" not in str(info.value)


@needs_cc
def test_a_wrong_kernel_is_refused(fresh, monkeypatch):
    reg = Regressor(load_robot("ever6"))
    real = kernel_mod._source
    monkeypatch.setattr(kernel_mod, "_source", lambda r: real(r).replace("res[0] = out + k * ", "res[0] = out + 0 * "))
    assert kernel_mod.compiled_kernel(reg) is None  # every sample written to row 0: fails the check
    with pytest.raises(ModelError, match="disagrees with pinocchio"):
        kernel_mod.compiled_kernel(reg, required=True)


def test_backend_setting(monkeypatch):
    monkeypatch.setenv("SYSID_REGRESSOR_KERNEL", "pinocchio")
    assert kernel_mod.backend_setting() == "pinocchio"
    monkeypatch.setenv("SYSID_REGRESSOR_KERNEL", "gpu")
    with pytest.raises(InputError, match="SYSID_REGRESSOR_KERNEL"):
        kernel_mod.backend_setting()


@needs_cc
def test_load_dependent_coulomb_has_its_own_kernel(fresh):
    """fl's column holds the nominal gravity (inertias as constants): its own key and library, = pinocchio."""
    robot = load_robot("ever6")
    plain = Regressor(robot)
    load = Regressor(robot, FrictionModel.uniform(robot.joints, ("fv", "fc", "fl")))
    assert kernel_mod._key(load) != kernel_mod._key(plain)
    kernel = kernel_mod.compiled_kernel(load, required=True)
    q, dq, ddq = random_states(load, 200, seed=3)
    want = load.compact(q, dq, ddq, backend="pinocchio")
    # the same algebra as pinocchio's regressor and gravity in another operation order: ~1e-15 relative
    np.testing.assert_allclose(kernel(q, dq, ddq, np.empty_like(want)), want, rtol=0, atol=1e-13 * np.max(np.abs(want)))
    assert kernel_mod.compiled_kernel(plain, required=True).path != kernel.path
