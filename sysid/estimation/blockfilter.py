"""The zero-phase low-pass of :func:`sysid.signals.lowpass` for many columns, as block matrix products.

Parallel filtering sends every regressor column through the torque's filter: hundreds of
columns per sample. ``scipy.signal.sosfiltfilt`` runs a scalar recursion per column (~20 ns
per column and sample); written as a state-space recursion over blocks of P samples::

    y_block = T u_block + O s,        s' = A^P s + R u_block

(T the P × P Toeplitz matrix of the impulse response, O and R the state's output and input
maps), the work becomes BLAS products over all columns at once, and Python loops only over
blocks (~5 ns per column and sample for ever6's 310 columns). The state is that of sosfilt's
cascade of transposed direct-form II sections, so ``sosfiltfilt``'s odd extension and
initial conditions are reproduced exactly and the output equals ``lowpass`` to rounding
(relative 1e-13, a test checks it). The backward pass evaluates only the kept samples.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import scipy.signal

from sysid.signals.filtering import Preprocessing, lowpass

__all__ = ["parallel_lowpass"]

#: Blocks per streamed segment of :meth:`_BlockFilter.filtfilt` (a segment of a few hundred
#: samples × a few hundred columns stays in the CPU cache).
_SEGMENT = 12


@dataclass(frozen=True)
class _BlockFilter:
    """The block matrices of one filter (module docstring), built from its SOS sections."""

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


@functools.lru_cache(maxsize=16)
def _block_filter(spec: Preprocessing, dt: float) -> _BlockFilter:
    from sysid.signals.filtering import _sos  # the very sections lowpass uses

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
