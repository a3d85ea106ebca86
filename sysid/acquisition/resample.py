"""Cleaning an imported log and resampling it onto the uniform time grid the fit needs.

Real logs are untidy: public arm logs show 2–12 ms gaps in a nominal 100 Hz log and 5.5 %
exactly repeated rows in a 1 kHz log. The fit needs a uniform grid, so every importer hands
its samples here as one or more :class:`Stream` (one per topic or file) and
:func:`resample_streams` does, per stream, in this order:

1. non-finite values (NaN/inf): an error naming the row, or the row is dropped with
   ``drop_nonfinite``;
2. exact repeats: a row equal to the previous one in its time and every value is dropped
   (counted);
3. time order: a time before the previous row's, or the same time with other values, is an
   error naming both rows;
4. plausibility (:func:`sysid.acquisition.import_checks.check_plausible`): values beyond
   1e6, positions beyond ±4π or jumping by more than π, a velocity inconsistent with the
   position: an error naming the column, the row and the likely cause;
5. stale rows (:func:`sysid.acquisition.import_checks.stale_positions`): positions repeated
   under a new time stamp while the arm moves. A row whose every value repeats is dropped;
   a row with fresh velocity/current/torque but a repeated position keeps those, and its
   position is interpolated from the fresh neighbours (both counted, before anything is
   differentiated). A row repeating its predecessor while the arm rests is kept: dropping
   it would let interpolation invent motion;
6. gaps: a step longer than ``max_gap_s`` is an error naming the row (interpolating across
   it would invent data); steps over 1.5 nominal steps are counted as gaps.

The grid step is ``1/rate_hz``, or the median step of the first stream rounded to 1 ns.
When that log's steps are irregular (some step differs from the median by over 1 %) and the
median rate lies within 2 % of a round rate (1, 1.25, 2, 2.5, 4, 5 or 8 × 10^k Hz), the grid
takes the round rate, so that logs of one robot at one nominal rate share one grid (a
uniform log keeps its own rate and comes through bit for bit).
The grid starts at the first stream's first sample and covers the span every stream
covers. Grid points within ``min(1 µs, dt/100)`` of a logged sample take that sample's values
unchanged, so a log that is already uniform comes through bit for bit; the rest are
interpolated: positions by a not-a-knot cubic spline (or linearly), every other channel
linearly. A missing velocity is the derivative of the position spline (or central
differences of the resampled positions for linear interpolation). The counts go into the
returned report, which the importers store as ``metadata["import"]["cleaning"]``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from sysid.acquisition.import_checks import check_plausible, constant_columns, refill_stale, stale_positions
from sysid.errors import DatasetError, InputError
from sysid.median import median as _median
from sysid.paths import check_allocation, shown

#: The highest rate [Hz] a log may be resampled at, given (``--rate``) or detected from its time steps.
MAX_RATE_HZ = 1e6

__all__ = ["MAX_RATE_HZ", "CleanOptions", "Resampled", "Stream", "grid_step_ns", "resample_streams"]

PositionInterp = Literal["cubic", "linear"]
_GAP_FACTOR = 1.5  # a step longer than this many nominal steps counts as a gap
_SNAP_NS = 1000  # grid points this close to a sample [ns] (at most dt/100) take its values
#: A grid may be at most this many times finer than the log's median step.
MAX_UPSAMPLING = 100.0
#: The lowest grid rate [Hz] (one sample per 1000 s): below it the step overflows nanoseconds.
MIN_RATE_HZ = 1e-3
_ROUND_MANTISSAS = (1.0, 1.25, 2.0, 2.5, 4.0, 5.0, 8.0)  # round rates: these x 10^k Hz
_ROUND_TOLERANCE = 0.02  # an irregular log's median rate this close to a round rate takes it


@dataclass(frozen=True)
class Stream:
    """One time series read from a log, before cleaning.

    Attributes:
        label: where it came from, for messages, e.g. ``log.csv`` or ``run.mcap topic /joint_states``.
        row_word: what one sample is called in that source, e.g. ``line`` or ``message``.
        t_ns: (N,) int64 sample times [ns] in source order, any origin (shared by all streams).
        rows: (N,) int64 number of each sample in the source (file line, message index).
        names: n model joint names, the columns of every channel.
        channels: channel name (``q``, ``dq``, ``current``, ``tau``) -> (N, n) float64 [SI].
        columns: channel -> n descriptions of the source columns for messages, e.g.
            ``column 'j1.q'``; optional.
        time_fix: the advice given when time goes backwards or stands still.
    """

    label: str
    row_word: str
    t_ns: np.ndarray
    rows: np.ndarray
    names: tuple[str, ...]
    channels: Mapping[str, np.ndarray]
    columns: Mapping[str, Sequence[str]] = field(default_factory=dict)
    time_fix: str = "sort the log by time, fix its timestamps or split it at that point"

    def __post_init__(self) -> None:
        t = np.asarray(self.t_ns)
        if t.ndim != 1 or t.dtype.kind not in "iu":
            raise InputError(f"{self.label}: t_ns must be a 1-D integer array [ns], got {t.dtype} {t.shape}")
        object.__setattr__(self, "t_ns", t.astype(np.int64))
        object.__setattr__(self, "rows", np.asarray(self.rows, dtype=np.int64))
        object.__setattr__(self, "names", tuple(self.names))
        shape = (len(t), len(self.names))
        channels = {k: np.asarray(v, dtype=np.float64) for k, v in self.channels.items()}
        bad = [k for k, v in channels.items() if v.shape != shape]
        if self.rows.shape != t.shape or bad or not channels:
            raise InputError(f"{self.label}: expected rows (N,) and channels of shape {shape}, got bad {bad}")
        object.__setattr__(self, "channels", channels)

    def where(self, i: int) -> str:
        """``'<label> <row_word> <row>'`` of sample i."""
        return f"{self.label} {self.row_word} {int(self.rows[i])}"

    def column(self, channel: str, j: int) -> str:
        """Description of the source column of ``channel`` for joint j."""
        cols = self.columns.get(channel)
        return cols[j] if cols else f"{channel} of {self.names[j]}"


@dataclass(frozen=True)
class CleanOptions:
    """How to clean and resample.

    Attributes:
        rate_hz: grid rate [Hz]; None takes the median step of the first stream.
        max_gap_s: longest step [s] interpolated across; a longer one is an error.
        position_interp: ``cubic`` (not-a-knot spline, default) or ``linear`` for positions.
        drop_nonfinite: drop rows holding NaN/inf (counted) instead of failing.
    """

    rate_hz: float | None = None
    max_gap_s: float = 0.1
    position_interp: PositionInterp = "cubic"
    drop_nonfinite: bool = False

    def __post_init__(self) -> None:
        if self.rate_hz is not None and not (np.isfinite(self.rate_hz) and MIN_RATE_HZ <= self.rate_hz <= MAX_RATE_HZ):
            raise InputError(f"--rate: expected a rate in [{MIN_RATE_HZ:g}, {MAX_RATE_HZ:g}] Hz, got {shown(self.rate_hz)}; "
                             "e.g. --rate 100")
        if not (np.isfinite(self.max_gap_s) and self.max_gap_s > 0.0):
            raise InputError(f"--max-gap: expected a duration > 0 s, got {self.max_gap_s!r}; e.g. --max-gap 0.1")
        if self.position_interp not in ("cubic", "linear"):
            raise InputError(f"--interp: expected 'cubic' or 'linear', got {self.position_interp!r}")


@dataclass(frozen=True)
class Resampled:
    """The cleaned log on a uniform grid.

    Attributes:
        t: (M,) float64 times [s] since the first grid point, ``k * dt`` exactly (1 ns grid).
        names: n joint names.
        channels: channel -> (M, n) float64 [SI]; ``dq`` is present (logged or derived).
        start_ns: source-clock time of the first grid point [ns].
        report: JSON-ready counts (see the module docstring).
        notes: remarks for the user (derived velocity, downsampling, dropped rows).
    """

    t: np.ndarray
    names: tuple[str, ...]
    channels: dict[str, np.ndarray]
    start_ns: int
    report: dict[str, Any]
    notes: tuple[str, ...]


@dataclass
class _Clean:
    """One stream after steps 1–3: sorted unique times and their values."""

    stream: Stream
    t_ns: np.ndarray
    rows: np.ndarray
    channels: dict[str, np.ndarray]
    report: dict[str, Any]


def _clean(stream: Stream, options: CleanOptions) -> _Clean:
    """Steps 1–3 of the module docstring for one stream."""
    n_in = len(stream.t_ns)
    if n_in == 0:
        raise DatasetError(f"{stream.label}: no samples; give a log with data")
    t, rows, ch = stream.t_ns, stream.rows, dict(stream.channels)
    finite = np.ones(n_in, dtype=bool)
    for name, values in ch.items():
        finite &= np.isfinite(values).all(axis=1)
    if not finite.all():
        i = int(np.argmin(finite))
        if not options.drop_nonfinite:
            for name, values in ch.items():
                bad = np.flatnonzero(~np.isfinite(values[i]))
                if len(bad):
                    raise DatasetError(
                        f"{stream.where(i)}: {stream.column(name, int(bad[0]))} is {values[i, bad[0]]}; "
                        f"expected finite values; repair the log, cut it before that {stream.row_word}, "
                        "or pass --drop-nonfinite to drop such samples"
                    )
        t, rows, ch = t[finite], rows[finite], {k: v[finite] for k, v in ch.items()}
    steps = np.diff(t)
    same = np.ones(len(steps), dtype=bool)
    for values in ch.values():
        same &= (values[1:] == values[:-1]).all(axis=1)
    repeat = (steps == 0) & same
    keep = np.concatenate([[True], ~repeat])
    t, rows, ch = t[keep], rows[keep], {k: v[keep] for k, v in ch.items()}
    steps = np.diff(t)
    if (steps <= 0).any():
        i = int(np.argmax(steps <= 0))
        what = "goes backwards" if steps[i] < 0 else "does not advance (same time, other values)"
        raise DatasetError(
            f"{stream.label}: time {what} at {stream.row_word} {rows[i + 1]} (t = {(t[i + 1] - t[0]) * 1e-9:.6f} s "
            f"after {(t[i] - t[0]) * 1e-9:.6f} s at {stream.row_word} {rows[i]}, from the first sample); "
            f"{stream.time_fix}"
        )
    if len(t) < 2:
        raise DatasetError(f"{stream.label}: only {len(t)} distinct sample(s); a log needs at least 2 to import")
    check_plausible(t, ch, lambda i: f"{stream.label} {stream.row_word} {int(rows[i])}", stream.column)
    n_stale_rows = n_stale_q = 0
    if "q" in ch:
        stale = stale_positions(t, ch["q"], ch.get("dq"))
        if stale.any():
            whole = stale.copy()
            for values in ch.values():
                whole[1:] &= (values[1:] == values[:-1]).all(axis=1)
            n_stale_rows = int(whole.sum())
            t, rows, ch, stale = t[~whole], rows[~whole], {k: v[~whole] for k, v in ch.items()}, stale[~whole]
            n_stale_q = int(stale.sum())
            if n_stale_q:
                ch["q"] = refill_stale(t, ch["q"], stale, options.position_interp)
    if len(t) < 2:
        raise DatasetError(f"{stream.label}: only {len(t)} fresh sample(s) after dropping stale rows; "
                           "a log needs at least 2 to import")
    same = np.ones(len(t) - 1, dtype=bool)
    for values in ch.values():
        same &= (values[1:] == values[:-1]).all(axis=1)
    return _Clean(stream, t, rows, ch, {
        "label": stream.label,
        "row_word": stream.row_word,
        "rows_read": n_in,
        "nonfinite_dropped": int(n_in - finite.sum()),
        "repeats_dropped": int(repeat.sum()),
        "repeats_fraction": float(repeat.sum() / n_in),
        "stale_rows_dropped": n_stale_rows,
        "stale_positions_interpolated": n_stale_q,
        "stale_fraction": float((n_stale_rows + n_stale_q) / n_in),
        "stale_rows_kept": int(same.sum()),
    })


def _round_rate(rate: float) -> float | None:
    """The round rate within 2 % of ``rate`` [Hz], or None."""
    decade = 10.0 ** math.floor(math.log10(rate))
    for scale in (decade / 10.0, decade, decade * 10.0):
        for mantissa in _ROUND_MANTISSAS:
            if abs(rate / (mantissa * scale) - 1.0) <= _ROUND_TOLERANCE:
                return mantissa * scale
    return None


def grid_step_ns(t_ns: np.ndarray, rate_hz: float | None) -> tuple[int, str]:
    """(grid step [ns], where it came from) for a log with (N,) increasing times [ns].

    ``1/rate_hz`` when given; else the median step, or a round rate within 2 % of it when
    the steps are irregular (see the module docstring).
    """
    if rate_hz is not None:
        return int(round(1e9 / rate_hz)), "--rate"
    steps = np.diff(t_ns)
    median = _median(steps)
    if np.max(np.abs(steps - median)) > 0.01 * median:
        rounded = _round_rate(1e9 / median)
        if rounded is not None:
            return int(round(1e9 / rounded)), f"median step {median * 1e-6:.6g} ms, rounded to {rounded:g} Hz"
    return int(round(median)), "median step"


def _check_steps(clean: _Clean, dt_ns: int, tol_ns: int, options: CleanOptions) -> None:
    """Step 4 for one stream: reject long gaps, count gaps and irregular steps."""
    steps = np.diff(clean.t_ns)
    k = int(np.argmax(steps))
    where = f"{clean.stream.row_word} {clean.rows[k + 1]}"
    if steps[k] > options.max_gap_s * 1e9:
        raise DatasetError(
            f"{clean.stream.label}: a {steps[k] * 1e-9:.6g} s gap before {where} exceeds --max-gap "
            f"{options.max_gap_s:g} s; split the log there or raise --max-gap"
        )
    clean.report.update({
        "largest_step_s": float(steps[k] * 1e-9),
        "largest_step_before": where,
        "gaps": int((steps > _GAP_FACTOR * dt_ns).sum()),
        "irregular_steps": int((np.abs(steps - dt_ns) > tol_ns).sum()),
    })


def _linear(x: np.ndarray, values: np.ndarray, xg: np.ndarray) -> np.ndarray:
    return np.column_stack([np.interp(xg, x, values[:, j]) for j in range(values.shape[1])])


def _on_grid(clean: _Clean, grid_ns: np.ndarray, tol_ns: int) -> tuple[np.ndarray, np.ndarray]:
    """(snap mask (M,), index of the nearest sample (M,)) for the grid points."""
    t = clean.t_ns
    right = np.clip(np.searchsorted(t, grid_ns), 1, len(t) - 1)
    left = right - 1
    nearest = np.where(np.abs(t[left] - grid_ns) <= np.abs(t[right] - grid_ns), left, right)
    return np.abs(t[nearest] - grid_ns) <= tol_ns, nearest


def _check_grid_size(m: int, dt_ns: int, main, channels: int, rate_from: str) -> None:
    """Refuse, before allocating it, a grid finer than :data:`MAX_UPSAMPLING` times the log's own
    rate (resampling adds no information) or whose channels exceed the memory budget
    (:func:`sysid.paths.check_allocation`): ``--rate 1e6`` over a 24 s, 100 Hz log is 24 M samples."""
    n = len(main.stream.names)
    n_bytes = float(m) * 8.0 * (4 + 4 * channels * n)  # grid, time, flags; values, interpolation, the dataset
    median_ns = _median(np.diff(main.t_ns)) if len(main.t_ns) > 1 else dt_ns
    if median_ns > MAX_UPSAMPLING * dt_ns:
        raise InputError(f"{rate_from} {1e9 / dt_ns:g} Hz is {median_ns / dt_ns:.3g} times the log's own rate "
                         f"{1e9 / median_ns:.4g} Hz; resampling adds no information: give at most "
                         f"{MAX_UPSAMPLING:g} times it (--rate {MAX_UPSAMPLING * 1e9 / median_ns:.4g}), or omit --rate")
    check_allocation(n_bytes, f"{rate_from} {1e9 / dt_ns:g} Hz makes {m:,} samples of {n} joints",
                     f"the log's own rate is {1e9 / median_ns:.4g} Hz; give a --rate near it")


def resample_streams(streams: Sequence[Stream], options: CleanOptions | None = None) -> Resampled:
    """Clean each stream and resample all of them onto one uniform grid.

    Args:
        streams: one or more streams with the same joint names; the first sets the grid
            (origin and, without ``rate_hz``, step). Channels are merged; a channel given by
            two streams is an error.
        options: cleaning options (defaults: median step, 0.1 s longest gap, cubic positions).

    Returns:
        The resampled log: t (M,) [s], channels (M, n) [SI] including ``dq``.

    Raises:
        DatasetError: non-finite values, time going backwards or standing still with other
            values, a gap over ``max_gap_s``, fewer than 2 samples, or streams that do not
            overlap; the message names the source and row.
        InputError: streams with different joint names or the same channel twice.
    """
    options = options or CleanOptions()
    if not streams:
        raise InputError("resample_streams: no stream given")
    names = streams[0].names
    given = [c for s in streams for c in s.channels]
    if any(s.names != names for s in streams) or len(set(given)) != len(given) or "q" not in given:
        raise InputError(f"resample_streams: expected streams over {list(names)} with distinct channels "
                         f"including q, got {[(s.names, list(s.channels)) for s in streams]}")
    cleaned = [_clean(s, options) for s in streams]
    main = cleaned[0]
    dt_ns, rate_from = grid_step_ns(main.t_ns, options.rate_hz)
    if options.rate_hz is None and not 1e9 / max(dt_ns, 1) <= MAX_RATE_HZ:  # the bound --rate has
        raise DatasetError(
            f"{main.stream.label}: its median time step is {dt_ns if dt_ns > 0 else 0} ns, a rate of "
            f"{1e9 / max(dt_ns, 1):.3g} Hz, beyond {MAX_RATE_HZ:g} Hz: the time column is not in the unit given? "
            "check --time-unit (s, ms, us, ns), or give --rate")
    tol_ns = max(min(_SNAP_NS, dt_ns // 100), 0)
    for clean in cleaned:
        _check_steps(clean, dt_ns, tol_ns, options)
    origin = int(main.t_ns[0])
    start = max(int(c.t_ns[0]) for c in cleaned)
    stop = min(int(c.t_ns[-1]) for c in cleaned)
    k0 = -((origin - start + tol_ns) // dt_ns)  # ceil((start - tol - origin) / dt)
    k1 = (stop + tol_ns - origin) // dt_ns
    if k1 - k0 < 1:
        raise DatasetError(
            f"{' and '.join(c.stream.label for c in cleaned)}: the streams overlap for "
            f"{max(stop - start, 0) * 1e-9:.6g} s, less than two {dt_ns * 1e-9:g} s steps; "
            "give streams that cover the same time span"
        )
    _check_grid_size(k1 - k0 + 1, dt_ns, main, sum(len(s.channels) for s in streams) + 1, rate_from)
    grid_ns = origin + dt_ns * np.arange(k0, k1 + 1, dtype=np.int64)
    xg = (grid_ns - origin) * 1e-9
    out: dict[str, np.ndarray] = {}
    interpolated = np.zeros(len(grid_ns), dtype=bool)
    how: dict[str, str] = {}
    notes: list[str] = []
    for clean in cleaned:
        snap, nearest = _on_grid(clean, grid_ns, tol_ns)
        interpolated |= ~snap
        x = (clean.t_ns - origin) * 1e-9
        outside = (clean.t_ns < grid_ns[0] - tol_ns) | (clean.t_ns > grid_ns[-1] + tol_ns)
        clean.report["trimmed_samples"] = int(outside.sum())
        clean.report["interpolated_samples"] = int((~snap).sum())
        spline = None
        derive = "q" in clean.channels and "dq" not in given
        off = ~snap  # only these grid points are interpolated; the others copy their sample
        for name, values in clean.channels.items():
            res = values[nearest]
            cubic = name == "q" and options.position_interp == "cubic" and len(x) >= 4
            how[name] = "cubic spline (not-a-knot)" if cubic else "linear"
            if cubic and (off.any() or derive):
                from scipy.interpolate import CubicSpline  # only when something is interpolated

                spline = CubicSpline(x, values, axis=0, bc_type="not-a-knot")
                res[off] = spline(xg[off])
            elif off.any():
                res[off] = _linear(x, values, xg[off])
            out[name] = res
        if derive:
            if spline is not None:
                out["dq"] = spline.derivative()(xg)
                how["dq"] = "derivative of the position spline (no velocity in the log)"
            else:
                out["dq"] = np.gradient(out["q"], dt_ns * 1e-9, axis=0, edge_order=2 if len(xg) > 2 else 1)
                how["dq"] = "central differences of the resampled positions (no velocity in the log)"
            notes.append(f"no velocity in the log; dq is the {how['dq'].split(' (')[0]}")
        notes.extend(f"{clean.stream.label}: {note}" for note in constant_columns(clean.channels, clean.stream.column))
        if clean.report["nonfinite_dropped"]:
            notes.append(f"{clean.stream.label}: dropped {clean.report['nonfinite_dropped']} "
                         f"{clean.stream.row_word}s holding NaN/inf (--drop-nonfinite)")
    median_ns = _median(np.diff(main.t_ns))
    if dt_ns > _GAP_FACTOR * median_ns:
        notes.append(f"--rate {1e9 / dt_ns:g} Hz is below the log's {1e9 / median_ns:g} Hz: resampled "
                     "without anti-alias filtering; filter the log first if it holds fast content")
    m = len(grid_ns)
    report = {
        "rate_hz": 1e9 / dt_ns,
        "sample_time_s": dt_ns * 1e-9,
        "rate_from": rate_from,
        "log_median_step_s": median_ns * 1e-9,
        "max_gap_s": options.max_gap_s,
        "snap_tolerance_s": tol_ns * 1e-9,
        "samples_out": m,
        "duration_s": (m - 1) * dt_ns * 1e-9,
        "resampled": bool(interpolated.any()),
        "resampled_samples": int(interpolated.sum()),
        "resampled_fraction": float(interpolated.mean()),
        "interpolation": how,
        "rows_read": sum(c.report["rows_read"] for c in cleaned),
        "repeats_dropped": sum(c.report["repeats_dropped"] for c in cleaned),
        "stale_rows_dropped": sum(c.report["stale_rows_dropped"] for c in cleaned),
        "stale_positions_interpolated": sum(c.report["stale_positions_interpolated"] for c in cleaned),
        "nonfinite_dropped": sum(c.report["nonfinite_dropped"] for c in cleaned),
        "largest_step_s": max(c.report["largest_step_s"] for c in cleaned),
        "gaps": sum(c.report["gaps"] for c in cleaned),
        "streams": [c.report for c in cleaned],
    }
    t = (grid_ns - grid_ns[0]) / 1e9
    return Resampled(t, names, out, int(grid_ns[0]), report, tuple(notes))
