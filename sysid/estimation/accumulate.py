"""From datasets to normal equations: preprocessing windows, in one process or several.

:func:`chunk_normal_equations` is the unit of work: one window of one record, preprocessed
and turned into normal equations. It takes only picklable arguments (the regressor, plain
arrays, frozen settings) and touches no global state, so a process pool runs it with
``--workers`` and a Dask cluster with ``--scheduler`` (:mod:`sysid.estimation.distributed`).
"""

from __future__ import annotations

import collections
import contextlib
import itertools
import sys
from collections.abc import Callable, Iterable, Iterator, Sequence

import numpy as np

from sysid.errors import DatasetError, InputError, JointMismatchError
from sysid.estimation.blockfilter import parallel_lowpass
from sysid.estimation.kept_rate import kept_arrays_at
from sysid.median import median
from sysid.regressor.normal_equations import NormalEquations, compact_normal_equations
from sysid.regressor.regressor import Regressor
from sysid.signals.filtering import Preprocessing, settle_samples
from sysid.signals.windows import Window, plan_windows, process_window

__all__ = ["check_dataset", "chunk_normal_equations", "chunk_parts", "dataset_normal_equations", "default_chunk", "kept_arrays",
           "iter_window_tasks", "stderr_progress", "uniform_dt"]


def uniform_dt(t: np.ndarray, where: str) -> float:
    """The sample time [s] of a uniformly sampled record.

    Raises:
        DatasetError: steps differ by more than 1 % (resample on import first).
    """
    steps = np.diff(t)
    if steps.size == 0:
        raise DatasetError(f"{where}: a single sample cannot be fitted; record longer")
    dt = median(steps)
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
    # the robot's joints in the dataset's order: the dataset itself (select copies every channel)
    selected = dataset if tuple(dataset.names) == tuple(robot_joints) else dataset.select(list(robot_joints))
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
    torque before the kept samples are taken. Only the entries of :attr:`Regressor.layout`
    are evaluated, filtered and summed (same numbers as the whole regressor to rounding).
    """
    return chunk_parts(regressor, t, q, dq, tau, spec, dt, window, trim)[0][1]


def kept_arrays(regressor: Regressor, t: np.ndarray, q: np.ndarray, dq: np.ndarray | None, tau: np.ndarray,
                spec: Preprocessing, dt: float, window: Window, trim: int, step: int = 1) -> tuple:
    """One window processed as the fit does it, at its kept samples (M of them).

    ``step`` > 1 (a divisor of the decimation, parallel filtering only): the parallel filter run
    every ``step``-th sample, for the candidates' scoring passes (:mod:`sysid.estimation.kept_rate`);
    1 is the fit's processing.

    Returns:
        (z_fit, known_fit, tau_fit, z_raw, known_raw, tau_raw, keep): the compact regressor (M, nnz)
        and the known armature torque (M, n) [N·m] filtered like the torque (parallel filtering) and
        at the filtered states unfiltered, the torque to fit and the raw measured torque (M, n)
        [N·m], and the kept samples' indices into the window (M,).
    """
    if step > 1:
        return kept_arrays_at(regressor, t, q, dq, tau, spec, dt, window, trim, step)
    s = process_window(t, q, dq, tau, spec, dt, window, trim)
    z = regressor.compact(s.q, s.dq, s.ddq)  # (W, nnz)
    known = regressor.known_torque(s.ddq)
    keep = s.keep
    z_raw, known_raw = z[keep], known[keep]
    if spec.torque == "parallel":
        z_fit = parallel_lowpass(z, spec, dt, keep)
        del z
        known_fit = parallel_lowpass(known, spec, dt, keep) if np.any(known != 0.0) else np.zeros_like(known_raw)
    else:
        z_fit, known_fit = z_raw, known_raw
    return z_fit, known_fit, s.tau[keep], z_raw, known_raw, s.tau_raw[keep], keep


def chunk_parts(regressor: Regressor, t: np.ndarray, q: np.ndarray, dq: np.ndarray, tau: np.ndarray,
                spec: Preprocessing, dt: float, window: Window, trim: int,
                part_size: int | None = None, step: int = 1,
                ranges: list[tuple[int, int]] | None = None, pooled: bool = False) -> list[tuple[int, NormalEquations]]:
    """:func:`chunk_normal_equations` cut into the time blocks the window's kept samples fall in.

    Block ``k`` holds the record's samples ``[trim + k·part_size, trim + (k+1)·part_size)``
    (global indices): cross-validation's folds, cut from the very samples the fit sums, so
    the sum of the blocks is the fit's data (to rounding). Without ``part_size`` the window
    is one block, numbered 0. ``step``: see :func:`kept_arrays`. With ``ranges`` (ascending,
    disjoint global ``[a, b)`` within the window's kept span), block ``k`` holds the kept samples
    of range ``k`` instead, and kept samples between the ranges are dropped. ``pooled``: each
    block's sums over all joints as one row (:meth:`NormalEquations.pooled`), for scoring.

    Returns:
        ``[(k, normal equations of the window's kept samples in block k), ...]`` in time order.
    """
    z_fit, known_fit, tau_fit, z_raw, known_raw, tau_raw, keep = kept_arrays(regressor, t, q, dq, tau, spec, dt,
                                                                             window, trim, step)
    fit, raw = tau_fit - known_fit, tau_raw - known_raw
    names, joints = tuple(regressor.names), tuple(regressor.robot.joints)
    if ranges is not None:
        at = window.lo + keep  # (M,) global indices, ascending
        spans = [(int(np.searchsorted(at, a)), int(np.searchsorted(at, b))) for a, b in ranges]
    elif part_size is None:
        return [(0, compact_normal_equations(names, joints, regressor.layout, z_fit, fit, z_raw, raw, pooled))]
    else:
        block = (window.lo + keep - trim) // int(part_size)  # (M,) the block of each kept sample, non-decreasing
        cuts = np.flatnonzero(np.diff(block)) + 1
        spans = [(int(lo), int(hi)) for lo, hi in zip(np.r_[0, cuts], np.r_[cuts, len(keep)])]
    out = []
    for k, (lo, hi) in enumerate(spans):
        rows = slice(lo, hi)
        out.append((k if ranges is not None else int(block[lo]),
                    compact_normal_equations(names, joints, regressor.layout, z_fit[rows], fit[rows], z_raw[rows],
                                             raw[rows], pooled)))
    return out


def _run(args: tuple) -> list[tuple[int, NormalEquations]]:
    from sysid.threads import blas_threads

    with blas_threads(1):  # one BLAS thread per window: parallelism comes from processes, never over-subscribed
        return chunk_parts(*args)


def default_chunk(regressor: Regressor) -> int:
    """Kept samples per window so that one window's compact regressor stays near 40 MB."""
    return int(min(20000, max(1000, 5_000_000 // regressor.layout.nnz)))


def iter_window_tasks(blocks: Iterable, joints: Sequence[str], spec: Preprocessing, dt: float, chunk: int,
                      where: str) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, Window]]:
    """The windows of a record that arrives in consecutive blocks (bounded memory).

    Args:
        blocks: consecutive :class:`sysid.dataset.Dataset` blocks of one record (a single
            dataset is one block).
        joints: the robot's identified joints; each block is checked and reduced to them.
        spec, dt: preprocessing and sample time [s].
        chunk: kept samples per window.
        where: file name for messages.

    Yields:
        (t, q, dq, tau, window): the window's samples ``[lo, hi)`` and its global indices,
        exactly the windows :func:`sysid.signals.plan_windows` makes for the whole record.
    """
    trim = spec.trim_samples(dt)
    margin = settle_samples(spec, dt)
    chunk = max(int(chunk) - int(chunk) % spec.decimate, spec.decimate)
    buffers: list[list[np.ndarray]] = [[], [], [], []]
    start = 0  # global index of the buffer's first sample
    end = 0  # global index after the buffer's last sample
    keep_lo = trim
    last_t = None

    def take(lo: int, hi: int) -> tuple[np.ndarray, ...]:
        # only the buffered pieces the window overlaps are copied (concatenating the whole
        # buffer, a block and more, and slicing it kept that copy alive with the window)
        out = []
        for pieces in buffers:
            parts, at = [], start
            for piece in pieces:
                a, b = max(lo - at, 0), min(hi - at, len(piece))
                if a < b:
                    parts.append(piece[a:b])
                at += len(piece)
            out.append(np.concatenate(parts))
        return tuple(out)

    def drop_before(index: int) -> list[list[np.ndarray]]:
        # whole pieces before ``index`` go, the first kept one is sliced (a view): no copy
        kept = []
        for pieces in buffers:
            at, rest = start, []
            for piece in pieces:
                if at + len(piece) > index:
                    rest.append(piece[max(index - at, 0):])
                at += len(piece)
            kept.append(rest)
        return kept

    for block in blocks:
        ds = check_dataset(block, joints, where)
        if ds.n_samples == 0:
            continue
        if last_t is not None and abs(float(ds.t[0]) - last_t - dt) > 0.01 * dt:
            raise DatasetError(f"{where}: sample times jump from {last_t:.6g} s to {ds.t[0]:.6g} s; resample on import")
        if ds.n_samples > 1:
            uniform_dt(ds.t, where)
        last_t = float(ds.t[-1])
        for buffer, values in zip(buffers, (ds.t, ds.q, ds.dq, ds.tau)):
            buffer.append(np.asarray(values))
        end += ds.n_samples
        while end - keep_lo >= chunk + margin:
            keep_hi = keep_lo + chunk
            lo = max(0, keep_lo - margin)
            yield (*take(lo, keep_hi + margin), Window(lo, keep_hi + margin, keep_lo, keep_hi))
            keep_lo = keep_hi
            drop = max(keep_lo - margin, 0) - start
            if drop > 0:
                buffers = drop_before(start + drop)
                start += drop
    if end == 0:
        raise DatasetError(f"{where}: no samples; record or import a log first")
    last = end - trim
    if last - keep_lo < 2 and keep_lo == trim:
        plan_windows(end, dt, spec, chunk)  # raises the "shorter than its trimmed edges" error
    while keep_lo < last:
        keep_hi = min(keep_lo + chunk, last)
        lo, hi = max(0, keep_lo - margin), min(end, keep_hi + margin)
        yield (*take(lo, hi), Window(lo, hi, keep_lo, keep_hi))
        keep_lo = keep_hi


def dataset_normal_equations(
    regressor: Regressor,
    dataset,
    spec: Preprocessing,
    dt: float,
    chunk: int | None = None,
    workers: int = 1,
    progress: Callable[[int, int], None] | None = None,
    where: str = "dataset",
    executor=None,
    parts: list | None = None,
    part_size: int | None = None,
    step: int = 1,
) -> NormalEquations:
    """Normal equations of a whole record, window by window, in bounded memory.

    Args:
        regressor: the regressor of the robot's identified joints.
        dataset: a :class:`sysid.dataset.Dataset`, or an iterable of consecutive blocks of one
            (:func:`sysid.dataset.iter_dataset_chunks`).
        spec: preprocessing settings; dt: its sample time [s].
        chunk: kept samples per window (default :func:`default_chunk`).
        workers: processes (1 runs in this process), at most the usable cores
            (:func:`sysid.threads.usable_cores`); at most workers + 1 windows are in flight.
        progress: called with (windows done, 0) as windows finish (the total is not known
            while streaming).
        where: file name for messages.
        executor: where windows run instead of ``workers``: any object with
            ``submit(fn, *args) -> future`` (``future.result()``), an ``in_flight`` bound and
            optionally ``share(value)`` (e.g. :class:`sysid.estimation.distributed.DaskExecutor`).
        parts: a list to which contiguous time blocks' normal equations are appended in time
            order (for cross-validation): each window's, or with ``part_size`` each block of
            that many samples (:func:`chunk_parts`: the windows stay those of ``chunk``, so the
            blocks are cut from the fit's own processing); their sum is the return value.
        part_size: samples per block of ``parts`` (a multiple of the decimation step), or None.
        step: the rigid-body regressor's sample step (:func:`kept_arrays`; 1: the fit's processing).

    Window results are added in window order whatever runs them, so every backend gives the
    same sums.
    """
    if workers < 1:
        raise InputError(f"--workers must be >= 1, got {workers}")
    if part_size is not None and (part_size < 1 or part_size % spec.decimate):
        raise InputError(f"part_size must be a positive multiple of the decimation {spec.decimate}, got {part_size}")
    if executor is None and workers > 1:
        from sysid.threads import usable_cores

        workers = min(workers, usable_cores())  # never more processes than cores to run them
    blocks = [dataset] if hasattr(dataset, "names") else dataset
    chunk = chunk or default_chunk(regressor)
    trim = spec.trim_samples(dt)

    def tasks(shared) -> Iterator[tuple]:
        for t, q, dq, tau, w in iter_window_tasks(blocks, regressor.robot.joints, spec, dt, chunk, where):
            yield (shared, t, q, dq, tau, spec, dt, w, trim, part_size, step)

    total = NormalEquations.zeros(tuple(regressor.names), tuple(regressor.robot.joints))
    done = 0
    block: list = []  # [k, sums] of the block being filled (part_size: it may span windows)

    def collect(pieces: list[tuple[int, NormalEquations]]) -> None:
        nonlocal total, done
        for k, part in pieces:
            total = total + part
            if parts is None:
                continue
            if part_size is None:
                parts.append(part)
            elif block and block[0] == k:
                block[1] = block[1] + part
            else:
                if block:
                    parts.append(block[1])
                block[:] = [k, part]
        done += 1
        if progress is not None:
            progress(done, 0)

    local = tasks(regressor)
    # A pool starts only for a second window: a one-window log would pay its start-up for nothing.
    head = list(itertools.islice(local, 2)) if executor is None and workers > 1 else []
    if executor is None and (workers == 1 or len(head) < 2):
        for task in itertools.chain(head, local):
            collect(_run(task))
    else:
        with contextlib.ExitStack() as stack:
            if executor is None:
                from concurrent.futures import ProcessPoolExecutor  # multiprocessing: only with workers

                executor = stack.enter_context(ProcessPoolExecutor(max_workers=workers))
                in_flight = workers + 1  # one queued beside the running ones: each is a window's samples (8 MB)
                queued = itertools.chain(head, local)
            else:
                in_flight = int(getattr(executor, "in_flight", 2))
                queued = tasks(executor.share(regressor) if hasattr(executor, "share") else regressor)
            pending: collections.deque = collections.deque()
            for task in queued:
                pending.append(executor.submit(_run, task))
                while len(pending) >= in_flight:
                    collect(pending.popleft().result())
            while pending:
                collect(pending.popleft().result())
    if block:
        parts.append(block[1])  # type: ignore[union-attr]
    return total


def stderr_progress(label: str) -> Callable[[int, int], None]:
    """A progress callback that redraws one line on stderr (only when stderr is a terminal, so
    logs and the one-line error contract stay clean)."""
    def report(done: int, total: int) -> None:
        if not sys.stderr.isatty():
            return
        sys.stderr.write(f"\r{label}: {done} windows" + (f"/{total}" if total else ""))
        sys.stderr.flush()
    return report
