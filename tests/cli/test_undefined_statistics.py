"""Issue 14: undefined statistics are null with a reason, never 1e300 or a ratio of round-offs."""

from __future__ import annotations

import json
import math

import numpy as np

from sysid.estimation.fit import metrics_of
from sysid.regressor.identified_io import rel_std_or_null


class _Equations:
    """The figures metrics_of reads from normal equations, for two joints: one moving, one constant."""

    joints = ("moving", "constant")
    n_samples = 10_000

    def __init__(self) -> None:
        rng = np.random.default_rng(0)
        self.tau = np.column_stack([rng.normal(0.0, 1.0, self.n_samples), np.full(self.n_samples, 2.1)])  # 2.1: not exact in binary, std is round-off
        self.sum_raw = self.tau.sum(axis=0)
        ttt = (self.tau ** 2).sum(axis=0)
        self.ttt_raw = ttt  # Σ τ² per joint (the relative error's denominator)
        mean = self.sum_raw / self.n_samples
        self._std = np.sqrt(np.maximum(ttt / self.n_samples - mean ** 2, 0.0))  # the same E[τ²] − E[τ]² formula

    def raw_std(self) -> np.ndarray:
        return self._std

    def rmse(self, phi, raw=True) -> np.ndarray:
        return np.array([0.05, 3e-7])  # a good fit, and the round-off of a perfect one

    def ssr(self, phi, raw=True) -> np.ndarray:
        return self.rmse(phi) ** 2 * self.n_samples


def test_nrmse_of_a_constant_torque_joint_is_null_with_its_reason():
    metrics = metrics_of(_Equations(), np.zeros(1))
    assert math.isclose(metrics.nrmse_per_joint[0], 0.05, rel_tol=0.05)  # rmse / std, std ≈ 1 by construction
    out = json.loads(json.dumps(metrics.to_dict(_Equations.joints)))
    assert out["nrmse_per_joint"]["constant"] is None and "constant" in out["nrmse_null"]["constant"]
    assert set(out["nrmse_null"]) == {"constant"}


def test_rel_std_of_a_zero_parameter_is_null_with_its_reason():
    values = np.array([2.0, 0.0, -1.0])
    std = np.array([0.2, 1.46, 0.5])
    rel = 100.0 * std / np.maximum(np.abs(values), 1e-300)  # what FitResult.beta_rel_std computes
    out = rel_std_or_null(values, rel)
    assert out["rel_std_percent"] == [10.0, None, 50.0] and "value is 0" in out["rel_std_percent_null"]
    assert "rel_std_percent_null" not in rel_std_or_null(values[[0, 2]], rel[[0, 2]])
