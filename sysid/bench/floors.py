"""The floors the hot paths are measured against, and best-of-n timing.

A floor is the least work a hot path cannot avoid, measured in the same run on the same
samples, so that a ratio does not depend on the machine or on what else runs on it:

* regressor accumulation: the bare ``pin.computeJointTorqueRegressor`` call once per sample,
  in a plain Python loop over the samples (no copy, no filtering, no sums);
* observer replay: the bare ``pin.crba``, ``pin.computeCoriolisMatrix`` and
  ``pin.computeGeneralizedGravity`` calls once per sample (the terms M, C, G the observer
  equations are written in);
* the simulator: the bare ``pin.aba`` calls of RK4 (4 per substep), on fixed arrays;
* the QP: scipy's bounded-variable least squares on the same problem
  (:func:`sysid.estimation.qp.solve_bvls`).

Timings are the minimum of several repeats: on a shared machine other work only ever adds
time, so the minimum is the best estimate of the cost itself.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
import pinocchio as pin

from sysid.errors import InputError

__all__ = ["best_time", "regressor_floor", "observer_floor", "aba_floor"]


def best_time(fn: Callable[[], object], repeats: int) -> float:
    """Minimum wall time [s] of ``repeats`` calls of ``fn`` (>= 1)."""
    if repeats < 1:
        raise InputError(f"repeats must be >= 1, got {repeats}")
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def regressor_floor(model: pin.Model, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> float:
    """Wall time [s] of the bare joint-torque-regressor call on every sample of (N, n) arrays."""
    data = model.createData()
    start = time.perf_counter()
    for qk, vk, ak in zip(q, dq, ddq):
        pin.computeJointTorqueRegressor(model, data, qk, vk, ak)
    return time.perf_counter() - start


def observer_floor(model: pin.Model, q: np.ndarray, dq: np.ndarray) -> float:
    """Wall time [s] of the bare M, C and G calls on every sample of (N, n) arrays."""
    data = model.createData()
    start = time.perf_counter()
    for qk, vk in zip(q, dq):
        pin.crba(model, data, qk)
        pin.computeCoriolisMatrix(model, data, qk, vk)
        pin.computeGeneralizedGravity(model, data, qk)
    return time.perf_counter() - start


def aba_floor(model: pin.Model, calls: int) -> float:
    """Wall time [s] of ``calls`` bare ABA calls at a fixed state."""
    data = model.createData()
    q, v, tau = np.full(model.nq, 0.3), np.full(model.nv, 0.1), np.ones(model.nv)
    start = time.perf_counter()
    for _ in range(calls):
        pin.aba(model, data, q, v, tau)
    return time.perf_counter() - start
