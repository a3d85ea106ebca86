"""Cross-validation on a long log (more than one block): bounded folds, the head only, the fit on the whole.

The block sizes are shrunk for the test (a 20 s, 100 Hz log of 2000 samples is "long" with
blocks of 400), so the path a 1 h, 1 kHz log takes runs in seconds.
"""

from __future__ import annotations

import numpy as np
import pytest

from sysid.dataset import write_dataset
from sysid.estimation import FitOptions, FitSettings, accumulate, identify, pipeline
from sysid.regressor import Regressor

from tests.helpers import synthetic_dataset


@pytest.fixture()
def long_log(ever6, tmp_path, monkeypatch):
    monkeypatch.setattr(pipeline, "BLOCK_SAMPLES", 400)
    monkeypatch.setattr(pipeline, "CV_HEAD_SAMPLES", 800)
    path = tmp_path / "long.mcap"
    write_dataset(synthetic_dataset(ever6, Regressor(ever6).nominal(), seconds=20.0, seed=3), path)
    return path


def test_candidates_read_the_head_and_the_fit_reads_the_whole_log(ever6, long_log, monkeypatch):
    raw_per_pass: list[int] = []
    real = accumulate.dataset_normal_equations

    def counted(regressor, blocks, *args, **kwargs):
        def through():
            n = 0
            for block in blocks:
                n += block.n_samples
                yield block
            raw_per_pass.append(n)
        return real(regressor, through(), *args, **kwargs)

    monkeypatch.setattr(pipeline, "dataset_normal_equations", counted)
    settings = FitSettings(options=FitOptions(consistency="none"), chunk=100)
    result, extra = identify(ever6, [long_log], [], settings)
    candidates = len(extra["selection"]["scores_rmse_Nm"]) // len(pipeline.PRIOR_CANDIDATES)
    # every cut-off candidate reads the head (two blocks of 400), the chosen one then the whole log
    assert raw_per_pass == [800] * candidates + [2000]
    assert extra["inputs"][0]["samples_raw"] == 2000  # params.json describes the whole record
    # at most 2·CV_BLOCKS folds however many windows the head has (here 8 windows of 100)
    assert 2 <= extra["selection"]["folds"] <= 2 * pipeline.CV_BLOCKS

    # the reported fit is the whole log's with the chosen options: the same as asking for them
    selection = extra["selection"]
    chosen = FitSettings(options=FitOptions(consistency="none"), chunk=100, cutoff_hz=selection["cutoff_hz"],
                         prior=selection["prior"], trim_s=selection["common_trim_s"])
    again, _ = identify(ever6, [long_log], [], chosen)
    # Same samples, windows, options and solver. Not the same bits: measured 1.6e-11 relative
    # (3.8e-15 absolute), not explained (two explicit runs agree bit for bit); 1e-9 is far below
    # any parameter's std and far above that rounding.
    np.testing.assert_allclose(result.phi, again.phi, rtol=1e-9, atol=1e-12)


def test_fold_groups_stay_contiguous_and_bounded():
    groups = pipeline._FoldGroups(limit=4)
    for k in range(11):
        groups.append(np.array([float(k)]))
    assert len(groups) <= 4 and sum(groups.counts) == 11
    # contiguous: each group sums a run of consecutive windows, in order
    starts = np.cumsum([0] + groups.counts[:-1])
    for group, start, count in zip(groups, starts, groups.counts):
        assert float(group[0]) == sum(range(start, start + count))


def test_pooled_folds_score_as_the_per_joint_ones(ever6, long_log, monkeypatch):
    """A long log's folds are kept pooled over joints (1/n of the memory): the same scores to
    rounding, hence the same choice, as folds kept joint by joint."""
    from sysid.regressor.normal_equations import NormalEquations

    settings = FitSettings(options=FitOptions(consistency="none"), chunk=100)
    _, pooled = identify(ever6, [long_log], [], settings)
    monkeypatch.setattr(NormalEquations, "pooled", lambda self: self)  # keep the rows
    _, rows = identify(ever6, [long_log], [], settings)
    a, b = pooled["selection"], rows["selection"]
    assert (a["cutoff_hz"], a["prior"]) == (b["cutoff_hz"], b["prior"])
    assert a["scores_rmse_Nm"].keys() == b["scores_rmse_Nm"].keys()
    for key, score in a["scores_rmse_Nm"].items():
        # the same sums added in another order (joints first): 1e-9 relative is far above the
        # rounding that changes in the QP solutions and far below any real difference of a fold
        assert score == pytest.approx(b["scores_rmse_Nm"][key], rel=1e-9), key
