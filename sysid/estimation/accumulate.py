"""From datasets to normal equations: preprocessing windows, in one process or several.

:func:`chunk_normal_equations` is the unit of work: one window of one record, preprocessed
and turned into normal equations. It takes only picklable arguments (the regressor, plain
arrays, frozen settings) and touches no global state, so a process pool runs it with
``--workers`` and a distributed engine could run it unchanged.
"""

from __future__ import annotations

import collections
import functools
import sys
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np
import scipy.signal

from sysid.errors import DatasetError, InputError, JointMismatchError
from sysid.regressor.normal_equations import NormalEquations, compact_normal_equations
from sysid.regressor.regressor import Regressor
from sysid.signals.filtering import Preprocessing, lowpass, settle_samples
from sysid.signals.windows import Window, plan_windows, process_window

__all__ = ["check_dataset", "chunk_normal_equations", "dataset_normal_equations", "default_chunk", "iter_window_tasks",
           "parallel_lowpass", "stderr_progress", "uniform_dt"]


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


@dataclass(frozen=True)
class _BlockFilter:
    """The zero-phase filter of :func:`sysid.signals.lowpass` as block matrix products.

    ``scipy.signal.sosfiltfilt`` runs a scalar recursion per column; the regressor has
    hundreds of columns. Written as a state-space recursion over blocks of P samples
    (``y_block = T u_block + O s``, ``s' = A^P s + R u_block``; T is the P × P Toeplitz
    matrix of the impulse response), the work becomes BLAS products over all columns at once
    and a Python loop over blocks only. The state is that of sosfilt's cascade of
    transposed direct-form II sections, so the odd extension and the initial conditions of
    ``sosfiltfilt`` are reproduced exactly: the output equals ``lowpass`` to rounding
    (relative 1e-13, a test checks it). The backward pass evaluates only the kept rows.
    """

    T: np.ndarray  # (P, P)
    O: np.ndarray  # (P, s)
    R: np.ndarray  # (s, P)
    AP: np.ndarray  # (s, s)
    zi: np.ndarray  # (s,) sosfilt_zi, flattened
    padlen: int
    P: int

    @classmethod
    def build(cls, sos: np.ndarray, block: int) -> _BlockFilter:
        sections = len(sos)
        size = 2 * sections

        def step(state: np.ndarray, u: float) -> tuple[np.ndarray, float]:
            w = state.reshape(sections, 2).copy()
            x = u
            for i, (b0, b1, b2, _, a1, a2) in enumerate(sos):
                y = b0 * x + w[i, 0]
                w[i, 0], w[i, 1] = b1 * x - a1 * y + w[i, 1], b2 * x - a2 * y
                x = y
            return w.ravel(), x

        a_mat, c_vec = np.empty((size, size)), np.empty(size)
        for j in range(size):
            a_mat[:, j], c_vec[j] = step(np.eye(size)[j], 0.0)
        b_vec, d = step(np.zeros(size), 1.0)
        powers = [np.eye(size)]
        for _ in range(block):
            powers.append(a_mat @ powers[-1])
        h = np.array([d] + [c_vec @ powers[i] @ b_vec for i in range(block - 1)])
        t_mat = np.zeros((block, block))
        for i in range(block):
            t_mat[i, : i + 1] = h[i::-1]
        o_mat = np.stack([c_vec @ powers[i] for i in range(block)])
        r_mat = np.stack([powers[block - 1 - j] @ b_vec for j in range(block)], axis=1)
        padlen = 3 * (2 * sections + 1 - min(int((sos[:, 2] == 0).sum()), int((sos[:, 5] == 0).sum())))
        return cls(t_mat, o_mat, r_mat, powers[block], scipy.signal.sosfilt_zi(sos).ravel(), padlen, block)

    def _ext_rows(self, x: np.ndarray, a: int, b: int, out: np.ndarray) -> np.ndarray:
        """Rows [a, b) of x's odd extension by padlen (zeros past its end) into out[: b - a]."""
        w, pl = x.shape[0], self.padlen
        e = np.arange(a, b)
        seg = out[: b - a]
        lo, hi = max(a, pl), min(b, pl + w)
        if lo < hi:
            seg[lo - a:hi - a] = x[lo - pl:hi - pl]
        front = e[e < pl]
        if front.size:
            seg[: front.size] = 2.0 * x[0] - x[pl - front]
        back = e[(e >= pl + w) & (e < w + 2 * pl)]
        if back.size:
            seg[back[0] - a:back[-1] + 1 - a] = 2.0 * x[w - 1] - x[2 * w + pl - 2 - back]
        if b > w + 2 * pl:
            seg[max(w + 2 * pl, a) - a:] = 0.0
        return seg

    def filtfilt(self, x: np.ndarray, start: int = 0, step: int = 1) -> np.ndarray:
        """``sosfiltfilt(sos, x, axis=0)[start::step]`` for x (W, C), with ``step`` dividing P.

        Both passes stream over segments of _SEGMENT blocks, so each segment's data stays in
        cache across its products; the backward pass runs on the forward output in place,
        the time reversal folded into the matrices (``J T J = Tᵀ``, ``J O``, ``R J``).
        """
        w, c = x.shape
        p, pl, seg = self.P, self.padlen, _SEGMENT
        length = w + 2 * pl
        nb = -(-length // p)
        off = nb * p - length  # the forward output sits at rows [off, nb·P): block grid aligned at its end
        fwd = np.empty((nb * p, c))
        fwd[:off] = 0.0
        buf = np.empty((seg * p, c))
        state = np.outer(self.zi, 2.0 * x[0] - x[pl])
        for b0 in range(0, nb, seg):
            b1 = min(nb, b0 + seg)
            u3 = self._ext_rows(x, b0 * p, b1 * p, buf).reshape(b1 - b0, p, c)
            states, state = self._states(self.AP, np.matmul(self.R, u3), state, forward=True)
            out = np.matmul(self.T, u3)
            out += np.matmul(self.O, states)
            stop = min(b1 * p, length)
            fwd[off + b0 * p:off + stop] = out.reshape(-1, c)[: stop - b0 * p]
        first = off + pl + start  # row of fwd holding kept sample 0
        phase = first % step
        rows = slice(phase, p, step)
        t_back, o_back, r_back = self.T.T[rows], self.O[::-1][rows], self.R[:, ::-1]
        per = p // step
        got = np.empty((nb * per, c))
        state = np.outer(self.zi, fwd[-1])
        for b1 in range(nb, 0, -seg):
            b0 = max(0, b1 - seg)
            u3 = fwd[b0 * p:b1 * p].reshape(b1 - b0, p, c)
            states, state = self._states(self.AP, np.matmul(r_back, u3), state, forward=False)
            out = np.matmul(t_back, u3)
            out += np.matmul(o_back, states)
            got[b0 * per:b1 * per] = out.reshape(-1, c)
        count = (w - 1 - start) // step + 1
        g0 = (first - phase) // step
        return got[g0:g0 + count]

    @staticmethod
    def _states(ap: np.ndarray, inputs: np.ndarray, state: np.ndarray, forward: bool) -> tuple[np.ndarray, np.ndarray]:
        """Block-start states of a segment from the entering state, and the state leaving it."""
        k = inputs.shape[0]
        states = np.empty_like(inputs)
        order = range(k) if forward else range(k - 1, -1, -1)
        for i in order:
            states[i] = state
            state = ap @ state
            state += inputs[i]
        return states, state


#: Blocks per streamed segment of :meth:`_BlockFilter.filtfilt` (a segment of a few hundred
#: samples × a few hundred columns stays in the CPU cache).
_SEGMENT = 12


@functools.lru_cache(maxsize=16)
def _block_filter(spec: Preprocessing, dt: float) -> _BlockFilter:
    from sysid.signals.filtering import _sos

    step = int(spec.decimate)
    return _BlockFilter.build(_sos(spec, dt), step * max(1, -(-16 // step)))


def parallel_lowpass(x: np.ndarray, spec: Preprocessing, dt: float, keep: np.ndarray | None = None) -> np.ndarray:
    """:func:`sysid.signals.lowpass` along axis 0 (same numbers to rounding), optionally only at ``keep``.

    Args:
        x: (W, C) samples.
        spec: filter settings; dt: sample time [s].
        keep: (M,) ascending indices with a constant step (the kept samples of a window), or None.

    Returns:
        (W, C), or (M, C) with ``keep``.
    """
    x = np.asarray(x, dtype=float)
    bf = _block_filter(spec, float(dt))
    if x.shape[0] <= bf.padlen:
        lowpass(x, spec, dt)  # raises the "too few samples" error
    if keep is None or len(keep) == 0:
        out = bf.filtfilt(x)
        return out if keep is None else out[keep]
    step = int(keep[1] - keep[0]) if len(keep) > 1 else bf.P
    if bf.P % step or np.any(np.diff(keep) != step):
        return bf.filtfilt(x)[keep]
    return bf.filtfilt(x, int(keep[0]), step)[: len(keep)]


def chunk_normal_equations(regressor: Regressor, t: np.ndarray, q: np.ndarray, dq: np.ndarray, tau: np.ndarray,
                           spec: Preprocessing, dt: float, window: Window, trim: int) -> NormalEquations:
    """Normal equations of one window (arrays are the window's samples ``[lo, hi)``).

    The regressor is evaluated at the filtered states of the whole window; with parallel
    filtering its columns (and the known armature torque) pass through the same filter as the
    torque before the kept samples are taken. Only the entries of :attr:`Regressor.layout`
    are evaluated, filtered and summed (same numbers as the whole regressor to rounding).
    """
    s = process_window(t, q, dq, tau, spec, dt, window, trim)
    z = regressor.compact(s.q, s.dq, s.ddq)  # (W, nnz)
    known = regressor.known_torque(s.ddq)
    keep = s.keep
    z_raw = z[keep]
    raw = s.tau_raw[keep] - known[keep]
    if spec.torque == "parallel":
        z_fit = parallel_lowpass(z, spec, dt, keep)
        del z
        known_fit = parallel_lowpass(known, spec, dt, keep) if np.any(known != 0.0) else 0.0
        fit = s.tau[keep] - known_fit
    else:
        z_fit = z_raw
        fit = s.tau[keep] - known[keep]
    return compact_normal_equations(tuple(regressor.names), tuple(regressor.robot.joints), regressor.layout, z_fit, fit,
                                    z_raw, raw)


def _run(args: tuple) -> NormalEquations:
    return chunk_normal_equations(*args)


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
        return tuple(np.concatenate(b)[lo - start:hi - start] for b in buffers)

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
                merged = [np.concatenate(b)[drop:] for b in buffers]
                buffers = [[m] for m in merged]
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
) -> NormalEquations:
    """Normal equations of a whole record, window by window, in bounded memory.

    Args:
        regressor: the regressor of the robot's identified joints.
        dataset: a :class:`sysid.dataset.Dataset`, or an iterable of consecutive blocks of one
            (:func:`sysid.dataset.iter_dataset_chunks`).
        spec: preprocessing settings; dt: its sample time [s].
        chunk: kept samples per window (default :func:`default_chunk`).
        workers: processes (1 runs in this process); at most 2·workers windows are in flight.
        progress: called with (windows done, 0) as windows finish (the total is not known
            while streaming).
        where: file name for messages.
    """
    if workers < 1:
        raise InputError(f"--workers must be >= 1, got {workers}")
    blocks = [dataset] if hasattr(dataset, "names") else dataset
    chunk = chunk or default_chunk(regressor)
    trim = spec.trim_samples(dt)
    tasks = ((regressor, t, q, dq, tau, spec, dt, w, trim)
             for t, q, dq, tau, w in iter_window_tasks(blocks, regressor.robot.joints, spec, dt, chunk, where))
    total = NormalEquations.zeros(tuple(regressor.names), tuple(regressor.robot.joints))
    done = 0
    if workers == 1:
        for task in tasks:
            total = total + _run(task)
            done += 1
            if progress is not None:
                progress(done, 0)
        return total
    with ProcessPoolExecutor(max_workers=workers) as pool:
        pending: collections.deque = collections.deque()
        for task in tasks:
            pending.append(pool.submit(_run, task))
            while len(pending) >= 2 * workers:
                total = total + pending.popleft().result()
                done += 1
                if progress is not None:
                    progress(done, 0)
        while pending:
            total = total + pending.popleft().result()
            done += 1
            if progress is not None:
                progress(done, 0)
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
