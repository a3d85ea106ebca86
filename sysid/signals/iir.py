"""Butterworth design and IIR filtering in numpy: the filters sysid runs, without ``scipy.signal``.

``scipy.signal`` costs 1.5–4 s to import on the project's 2-core machine (it pulls in
``scipy.stats``), more than a whole fit of a 30 s log; sysid needs three of its functions. This
module holds them:

* :func:`butter_lowpass_sos` — the digital Butterworth low-pass as second-order sections: the
  analog prototype's poles ``-exp(iπm/2N)`` scaled to the pre-warped cut-off
  ``4·tan(π·Wn/2)`` (``Wn`` the cut-off over Nyquist), the bilinear transform at ``fs = 2``,
  every zero at −1, conjugate pole pairs ordered from the farthest from the unit circle to
  the nearest with the gain on the first section (for odd orders the real pole comes first,
  with a pole at 0, and the zeros shared between it and the nearest pair as scipy does). The construction and section order follow
  ``scipy.signal.butter(..., output="sos")``; a test checks the coefficients to 1e-13.
* :class:`SosFilter` — a cascade of sections as one state-space recursion evaluated over
  blocks of P samples with matrix products (``y = T u + O s``, ``s' = A^P s + R u``: T the
  P × P Toeplitz matrix of the impulse response, O and R the state's output and input maps),
  so the work is BLAS over all columns and Python loops only over blocks. The state is that of
  a cascade of transposed direct-form II sections, so :meth:`SosFilter.filtfilt` reproduces
  ``sosfiltfilt``'s odd extension and initial conditions, and :meth:`SosFilter.lfilter`
  ``sosfilt``, both to rounding (relative 1e-13, tests check them against scipy).
* :func:`sosfiltfilt` — the zero-phase filter of a signal with a cached :class:`SosFilter`.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

__all__ = ["SosFilter", "butter_lowpass_sos", "cached_filter", "sos_poles", "sosfiltfilt"]

#: Blocks per streamed segment (a segment of a few hundred samples × columns stays in cache).
_SEGMENT = 12
#: Samples per block of :func:`sosfiltfilt`'s cached filters.
_BLOCK = 16


def butter_lowpass_sos(order: int, cutoff_hz: float, fs: float) -> np.ndarray:
    """Digital Butterworth low-pass of ``order`` at ``cutoff_hz`` for sample rate ``fs`` [Hz].

    Returns:
        (ceil(order / 2), 6) sections ``[b0, b1, b2, 1, a1, a2]``, unit gain at 0 Hz.
    """
    if not 1 <= int(order) <= 20 or int(order) != order:
        raise ValueError(f"Butterworth order must be an integer in 1..20, got {order!r}")
    wn = float(cutoff_hz) / (float(fs) / 2.0)
    if not 0.0 < wn < 1.0:
        raise ValueError(f"cut-off {cutoff_hz} Hz must lie strictly between 0 and Nyquist ({fs / 2.0} Hz)")
    n = int(order)
    m = np.arange(-n + 1, n, 2, dtype=float)
    warped = 4.0 * math.tan(math.pi * wn / 2.0)  # scipy's normalisation: fs = 2
    analog = warped * -np.exp(1j * math.pi * m / (2 * n))
    poles = (4.0 + analog) / (4.0 - analog)
    gain = warped ** n * float(np.real(1.0 / np.prod(4.0 - analog)))
    # Sections as scipy's "nearest" pairing builds them: poles taken from the nearest to the
    # unit circle on (each filling the last free section), each taking its nearest zeros among
    # n at −1 and, for odd orders, one at 0 (paired with the real pole's companion pole at 0).
    upper = [p for p in poles if p.imag > 0]
    real = [float(p.real) for p in poles if abs(p.imag) <= 1e-14 * abs(p)]
    order_of = sorted([(abs(p), "pair", p) for p in upper] + [(abs(r), "real", r) for r in real], key=lambda e: -e[0])
    spare_zero = n % 2 == 1  # the zero at 0 still free
    sections: list[list[float]] = []
    minus_ones = n
    for _, kind, p in order_of:
        takes_zero = spare_zero and (abs(p) < abs(p + 1.0) or minus_ones < 2)
        minus_ones -= 1 if takes_zero else 2
        b = [1.0, 1.0, 0.0] if takes_zero else [1.0, 2.0, 1.0]
        spare_zero = spare_zero and not takes_zero
        a = [1.0, -2.0 * p.real, abs(p) ** 2] if kind == "pair" else [1.0, -p, 0.0]
        sections.insert(0, b + a)
    sos = np.array(sections)
    sos[0, :3] *= gain
    return sos


def sos_poles(sos: np.ndarray) -> np.ndarray:
    """The poles of a cascade of sections (complex, one per non-zero root of each denominator)."""
    roots = [np.roots(section[3:]) for section in np.asarray(sos, dtype=float)]
    return np.concatenate(roots) if roots else np.zeros(0, dtype=complex)


#: The odd extension at each end of a record lasts until the filter's impulse response has decayed to
#: this (and never less than ``sosfiltfilt``'s default): the transient of the filter's initial state is
#: then gone before the first sample. With scipy's default (15 samples for 4th order) it was not: on
#: the noise-free MuJoCo UR5 at 1 kHz, a record's edges trimmed at a 1e-3 residual left the true
#: parameters a held-out error of 2.8e-3 N·m and the fit 1.02x that; with this padding 3.4e-4 and 0.67x.
PAD_RESIDUAL = 1e-3


def _min_padlen(sos: np.ndarray) -> int:
    """``sosfiltfilt``'s default padding: 3 × (2·sections + 1 − trailing-zero coefficients)."""
    return 3 * (2 * len(sos) + 1 - min(int((sos[:, 2] == 0).sum()), int((sos[:, 5] == 0).sum())))


def _padlen(sos: np.ndarray) -> int:
    """The odd extension's length: the samples for the slowest pole to decay to :data:`PAD_RESIDUAL`."""
    radius = float(np.max(np.abs(sos_poles(sos)))) if len(sos) else 0.0
    settle = math.ceil(math.log(PAD_RESIDUAL) / math.log(radius)) + 1 if 0.0 < radius < 1.0 else 0
    return max(_min_padlen(sos), int(settle))


@dataclass(frozen=True)
class SosFilter:
    """The block matrices of one cascade of sections (module docstring).

    Attributes:
        T: (P, P) lower-triangular Toeplitz matrix of the impulse response.
        O: (P, S) output of each block sample from the block-start state (S = 2·sections).
        R: (S, P) block-end state from each block input.
        AP: (S, S) the state transition over one block.
        zi: (S,) the steady state of a unit step input (``sosfilt_zi``, flattened).
        padlen: the odd extension's length in :meth:`filtfilt` (:data:`PAD_RESIDUAL`; a record of
            W samples gets ``min(padlen, W - 1)``, :meth:`pad`).
        min_padlen: ``sosfiltfilt``'s default padding; a record must be longer than it.
        P: samples per block.
    """

    T: np.ndarray
    O: np.ndarray
    R: np.ndarray
    AP: np.ndarray
    zi: np.ndarray
    padlen: int
    P: int
    min_padlen: int = 0

    def pad(self, w: int) -> int:
        """The odd extension's length for a record of ``w`` samples (> min_padlen)."""
        return min(self.padlen, int(w) - 1)

    @classmethod
    def build(cls, sos: np.ndarray, block: int = _BLOCK) -> SosFilter:
        """The matrices of ``sos`` ((S/2, 6) sections with a0 = 1) for blocks of ``block`` samples."""
        sos = np.asarray(sos, dtype=float)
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
        zi = np.linalg.solve(np.eye(size) - a_mat, b_vec)  # s = A s + b: the state under a constant 1
        return cls(t_mat, o_mat, r_mat, powers[block], zi, _padlen(sos), block, _min_padlen(sos))

    def lfilter(self, x: np.ndarray, initial: np.ndarray | None = None) -> np.ndarray:
        """``sosfilt`` along axis 0: x (W, C) through the cascade from state ``initial`` (S, C), zero if None."""
        x = np.asarray(x, dtype=float)
        w, c = x.shape
        p, seg = self.P, _SEGMENT
        nb = -(-w // p)
        padded = np.zeros((nb * p, c))
        padded[:w] = x
        out = np.empty((nb * p, c))
        state = np.zeros((self.zi.size, c)) if initial is None else np.array(initial, dtype=float)
        for b0 in range(0, nb, seg):
            b1 = min(nb, b0 + seg)
            u3 = padded[b0 * p:b1 * p].reshape(b1 - b0, p, c)
            states, state = self._states(np.matmul(self.R, u3), state, forward=True)
            y = np.matmul(self.T, u3)
            y += np.matmul(self.O, states)
            out[b0 * p:b1 * p] = y.reshape(-1, c)
        return out[:w]

    def _ext_rows(self, x: np.ndarray, a: int, b: int, out: np.ndarray, pl: int) -> np.ndarray:
        """Rows [a, b) of x's odd extension by ``pl`` (zeros past its end) into out[: b - a]."""
        w = x.shape[0]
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

    def filtfilt(self, x: np.ndarray, start: int = 0, step: int = 1, pad: int | None = None) -> np.ndarray:
        """``sosfiltfilt(sos, x, axis=0, padlen=L)[start::step]`` for x (W, C), with ``step`` dividing P;
        L = ``self.pad(W)``, or ``min(pad, W - 1)`` when ``pad`` is given.

        Both passes stream over segments of _SEGMENT blocks, so each segment's data stays in
        cache across its products; the backward pass runs on the forward output in place,
        the time reversal folded into the matrices (``J T J = Tᵀ``, ``J O``, ``R J``).
        Needs W > min_padlen.
        """
        w, c = x.shape
        p, seg = self.P, _SEGMENT
        pl = self.pad(w) if pad is None else min(int(pad), w - 1)
        length = w + 2 * pl
        nb = -(-length // p)
        off = nb * p - length  # the forward output sits at rows [off, nb·P): block grid aligned at its end
        fwd = np.empty((nb * p, c))
        fwd[:off] = 0.0
        buf = np.empty((seg * p, c))
        state = np.outer(self.zi, 2.0 * x[0] - x[pl])
        for b0 in range(0, nb, seg):
            b1 = min(nb, b0 + seg)
            u3 = self._ext_rows(x, b0 * p, b1 * p, buf, pl).reshape(b1 - b0, p, c)
            states, state = self._states(np.matmul(self.R, u3), state, forward=True)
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
            states, state = self._states(np.matmul(r_back, u3), state, forward=False)
            out = np.matmul(t_back, u3)
            out += np.matmul(o_back, states)
            got[b0 * per:b1 * per] = out.reshape(-1, c)
        count = (w - 1 - start) // step + 1
        g0 = (first - phase) // step
        return got[g0:g0 + count]

    def _states(self, inputs: np.ndarray, state: np.ndarray, forward: bool) -> tuple[np.ndarray, np.ndarray]:
        """Block-start states of a segment from the entering state, and the state leaving it."""
        k = inputs.shape[0]
        states = np.empty_like(inputs)
        order = range(k) if forward else range(k - 1, -1, -1)
        for i in order:
            states[i] = state
            state = self.AP @ state
            state += inputs[i]
        return states, state


@functools.lru_cache(maxsize=32)
def _cached(key: bytes, sections: int, block: int) -> SosFilter:
    return SosFilter.build(np.frombuffer(key, dtype=float).reshape(sections, 6), block)


def cached_filter(sos: np.ndarray, block: int = _BLOCK) -> SosFilter:
    """The :class:`SosFilter` of ``sos`` for blocks of ``block`` samples, built once per process."""
    sos = np.ascontiguousarray(sos, dtype=float)
    return _cached(sos.tobytes(), len(sos), int(block))


def sosfiltfilt(sos: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Zero-phase filtering of x (N, ...) along axis 0 with ``sos``'s cascade, run forward and back.

    Equal to ``scipy.signal.sosfiltfilt(sos, x, axis=0, padlen=min(N - 1, L))`` to rounding, L the
    padding to a :data:`PAD_RESIDUAL` decay; N must exceed scipy's default padding (3 × (2·sections
    + 1) for Butterworth sections).
    """
    x = np.asarray(x, dtype=float)
    shape = x.shape
    flat = x.reshape(shape[0], -1)
    bf = cached_filter(sos)
    if shape[0] <= bf.min_padlen:
        raise ValueError(f"{shape[0]} samples are too few to filter (need more than {bf.min_padlen})")
    return bf.filtfilt(flat).reshape(shape)
