"""From datasets to normal equations: preprocessing windows, in one process or several.

:func:`chunk_normal_equations` is the unit of work: one window of one record, preprocessed
and turned into normal equations. It takes only picklable arguments (the regressor, plain
arrays, frozen settings) and touches no global state, so a process pool runs it with
``--workers`` and a distributed engine could run it unchanged.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from sysid.errors import DatasetError, InputError, JointMismatchError
from sysid.regressor.normal_equations import NormalEquations, normal_equations_of
from sysid.regressor.regressor import Regressor
from sysid.signals.filtering import Preprocessing, lowpass
from sysid.signals.windows import Window, plan_windows, process_window

__all__ = ["check_dataset", "chunk_normal_equations", "dataset_normal_equations", "stderr_progress", "uniform_dt"]


def uniform_dt(t: np.ndarray, where: str) -> float:
    """The sample time [s] of a uniformly sampled record.

    Raises:
        DatasetError: steps differ by more than 1 % (resample on import first).
    """
    steps = np.diff(t)
    if steps.size == 0:
        raise DatasetError(f"{where}: a single sample cannot be fitted; record longer")
    dt = float(np.median(steps))
    if np.max(np.abs(steps - dt)) > 0.01 * dt:
        k = int(np.argmax(np.abs(steps - dt)))
        raise DatasetError(
            f"{where}: sample times are not uniform (step {steps[k]:.6g} s at sample {k}, median {dt:.6g} s); "
            "import the log with resampling (sysid import) first"
        )
    return dt


def check_dataset(dataset, robot_joints: Sequence[str], where: str):
    """The dataset's columns for the robot's identified joints, validated.

    Raises:
        JointMismatchError: a joint of the robot is missing from the dataset.
        DatasetError: non-finite values.
    """
    missing = [j for j in robot_joints if j not in dataset.names]
    if missing:
        raise JointMismatchError(
            f"{where}: joints {missing} of the robot are not in the dataset (it has {list(dataset.names)}); "
            "choose --joints among the dataset's joints or fit the robot it was recorded on"
        )
    selected = dataset.select(list(robot_joints))
    for name in ("q", "dq", "tau"):
        values = getattr(selected, name)
        if not np.all(np.isfinite(values)):
            row, col = np.argwhere(~np.isfinite(values))[0]
            raise DatasetError(f"{where}: {name} of {robot_joints[col]} is not finite at sample {row}")
    return selected


def chunk_normal_equations(regressor: Regressor, t: np.ndarray, q: np.ndarray, dq: np.ndarray, tau: np.ndarray,
                           spec: Preprocessing, dt: float, window: Window, trim: int) -> NormalEquations:
    """Normal equations of one window (arrays are the window's samples ``[lo, hi)``).

    The regressor is evaluated at the filtered states of the whole window; with parallel
    filtering its columns (and the known armature torque) pass through the same filter as the
    torque before the kept samples are taken.
    """
    s = process_window(t, q, dq, tau, spec, dt, window, trim)
    y = regressor.matrix(s.q, s.dq, s.ddq)  # (W, n, p)
    known = regressor.known_torque(s.ddq)
    keep = s.keep
    y_raw = y[keep]
    raw = s.tau_raw[keep] - known[keep]
    if spec.torque == "parallel":
        w, n, p = y.shape
        y_fit = lowpass(y.reshape(w, n * p), spec, dt).reshape(w, n, p)[keep]
        fit = s.tau[keep] - lowpass(known, spec, dt)[keep]
    else:
        y_fit = y_raw
        fit = s.tau[keep] - known[keep]
    return normal_equations_of(tuple(regressor.names), tuple(regressor.robot.joints), y_fit, fit, y_raw, raw)


def _run(args: tuple) -> NormalEquations:
    return chunk_normal_equations(*args)


def dataset_normal_equations(
    regressor: Regressor,
    dataset,
    spec: Preprocessing,
    dt: float,
    chunk: int = 20000,
    workers: int = 1,
    progress: Callable[[int, int], None] | None = None,
) -> NormalEquations:
    """Normal equations of a whole dataset, window by window.

    Args:
        regressor: the regressor of the robot's identified joints.
        dataset: a :class:`sysid.dataset.Dataset` holding those joints (validated by :func:`check_dataset`).
        spec: preprocessing settings; dt: its sample time [s].
        chunk: kept samples per window.
        workers: processes (1 runs in this process).
        progress: called with (windows done, windows total).
    """
    if workers < 1:
        raise InputError(f"--workers must be >= 1, got {workers}")
    windows = plan_windows(dataset.n_samples, dt, spec, chunk)
    trim = spec.trim_samples(dt)
    tasks = [(regressor, dataset.t[w.lo:w.hi], dataset.q[w.lo:w.hi], dataset.dq[w.lo:w.hi], dataset.tau[w.lo:w.hi],
              spec, dt, w, trim) for w in windows]
    total = NormalEquations.zeros(tuple(regressor.names), tuple(regressor.robot.joints))
    if workers == 1 or len(tasks) == 1:
        results = map(_run, tasks)
    else:
        pool = ProcessPoolExecutor(max_workers=workers)
        results = pool.map(_run, tasks)
    try:
        for k, part in enumerate(results, start=1):
            total = total + part
            if progress is not None:
                progress(k, len(tasks))
    finally:
        if workers > 1 and len(tasks) > 1:
            pool.shutdown()
    return total


def stderr_progress(label: str) -> Callable[[int, int], None]:
    """A progress callback that redraws one line on stderr (only when stderr is a terminal, so
    logs and the one-line error contract stay clean)."""
    def report(done: int, total: int) -> None:
        if not sys.stderr.isatty():
            return
        sys.stderr.write(f"\r{label}: {done}/{total} chunks")
        if done == total:
            sys.stderr.write("\n")
        sys.stderr.flush()
    return report
