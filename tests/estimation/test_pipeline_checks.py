"""identify checks each block of a log once (joints and finite values), where its windows are cut."""

from __future__ import annotations

import pytest

from sysid.dataset import write_dataset
from sysid.errors import JointMismatchError
from sysid.estimation import FitOptions, FitSettings, identify
from sysid.estimation import accumulate, pipeline
from sysid.regressor import Regressor

from tests.helpers import synthetic_dataset

# a fixed cut-off and prior: one pass over each file (no cross-validated candidates)
_SETTINGS = FitSettings(options=FitOptions(consistency="none"), cutoff_hz=10.0, prior=0.0)


@pytest.fixture()
def logs(ever6, tmp_path):
    phi = Regressor(ever6).nominal()
    paths = []
    for seed in (0, 1):
        path = tmp_path / f"run{seed}.mcap"
        write_dataset(synthetic_dataset(ever6, phi, seconds=8.0, seed=seed), path)
        paths.append(path)
    return paths


def test_each_block_is_checked_once_per_pass(ever6, logs, monkeypatch):
    """A pass over a log (one call of the window cutter) checks each of its blocks once: the
    pipeline no longer checks the first block before handing it over (issue 15)."""
    checks, passes = [], []
    check, cut = accumulate.check_dataset, accumulate.iter_window_tasks

    def counted_check(dataset, joints, where):
        checks.append(where)
        return check(dataset, joints, where)

    def counted_cut(blocks, joints, spec, dt, chunk, where):
        passes.append(where)
        return cut(blocks, joints, spec, dt, chunk, where)

    for module in (accumulate, pipeline):  # wherever a fit could call it from
        monkeypatch.setattr(module, "check_dataset", counted_check, raising=False)
    monkeypatch.setattr(accumulate, "iter_window_tasks", counted_cut)
    identify(ever6, [logs[0]], [logs[1]], _SETTINGS)
    assert set(passes) == set(map(str, logs))  # train (cross-validation blocks, then the fit) and validation
    assert sorted(checks) == sorted(passes)  # 800 samples: one block per pass, checked once


def test_a_log_without_a_joint_is_still_refused(ever6, tmp_path):
    """Without the pipeline's own pre-check the window cutter's check still names the file and the joint.

    (A dataset cannot hold non-finite values: the Dataset record refuses them on construction.)
    """
    ds = synthetic_dataset(ever6, Regressor(ever6).nominal(), seconds=8.0)
    other = ds.select(list(ever6.joints[:-1]))
    write_dataset(other, tmp_path / "fewer.mcap")
    with pytest.raises(JointMismatchError, match=r"fewer\.mcap: joints \['" + ever6.joints[-1]):
        identify(ever6, [tmp_path / "fewer.mcap"], [], _SETTINGS)
