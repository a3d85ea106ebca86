"""Which samples the cut-off and prior candidates are scored on: the whole log, or spread segments.

Every candidate cut-off is a pass over the data (filter, regressor, parallel filter, sums), so
scoring eight of them over a whole 1 kHz log cost eight fits. The choice needs minutes of data,
not hours: the candidates are scored on at most :data:`SCORE_SAMPLES` kept samples over all
training files. A file whose kept samples fit its share is scored whole, in
:data:`CV_BLOCKS` contiguous time blocks (cut from the fit's own windows,
:func:`sysid.estimation.accumulate.dataset_normal_equations`); a longer one on
:data:`CV_BLOCKS` segments of equal length spread evenly over the whole log, first to last
(not its head: a log whose motion changes is judged on all of it). Each segment is a time block
of the cross-validation, processed as one window with :data:`MARGIN_RESIDUAL` settling at each
side (or what the log holds there), so its samples are those of the whole log's processing to
that residual (segments whose margins overlap are one window). Every candidate is scored on the
same kept samples, a low cut-off's regressor filtered at the kept rate
(:mod:`sysid.estimation.kept_rate`). The cost of choosing is then bounded (eight passes over at
most 6 000 kept samples and their margins), whatever the log's length; the fit itself is one pass
over the whole log with the chosen options, the same pass an explicit fit makes.
"""

from __future__ import annotations

from sysid.errors import InputError
from sysid.estimation.accumulate import chunk_parts
from sysid.estimation.kept_rate import scoring_step
from sysid.regressor.normal_equations import NormalEquations
from sysid.regressor.regressor import Regressor
from sysid.signals.filtering import Preprocessing, settle_samples
from sysid.signals.windows import Window

__all__ = ["CV_BLOCKS", "MARGIN_RESIDUAL", "SCORE_SAMPLES", "file_budgets", "plan_segments", "segment_parts",
           "segment_span"]

#: Contiguous time blocks (or spread segments) per training file for cross-validation.
CV_BLOCKS = 4
#: Kept raw samples the candidates are scored on, at most, over all training files. Measured: the
#: same cut-off and prior as on every sample for 60 s and 300 s synthetic and a 16 s recorded
#: 1 kHz ever6 log (12 joints), and on the Kinova logs down to 3 000; 0.45 s less than 12 000
#: on a 12 s log (of 3.2 s).
SCORE_SAMPLES = 6_000
#: Residual of the filter's impulse response at a segment's edges: its margin is the trim of a record
#: (the settling the record's own edges get; the whole log's windows: 1e-12).
MARGIN_RESIDUAL = 1e-6  # = signals.filtering.TRIM_RESIDUAL (1e-3 let edge transients decide the choice)


def file_budgets(kept: list[int], budget: int = SCORE_SAMPLES) -> list[int | None]:
    """Each file's share of ``budget`` kept samples (None: the file is scored whole).

    Args:
        kept: each file's kept raw samples (after the scoring trim at both ends).
        budget: kept samples over all files.

    Returns:
        Per file None when every file fits the budget whole, else its share (proportional to its
        length, at least ``budget / (2·files)``; a file shorter than its share is scored whole).
    """
    total = sum(kept)
    if total <= budget:
        return [None] * len(kept)
    floor = budget // (2 * len(kept))
    shares = [max(floor, int(budget * k / total)) for k in kept]
    return [None if k <= s else s for k, s in zip(kept, shares)]


def plan_segments(n_samples: int, trim: int, decimate: int, budget: int,
                  segments: int = CV_BLOCKS) -> list[tuple[int, int]]:
    """``segments`` kept ranges ``[a, b)`` of equal length, spread evenly over ``[trim, n_samples - trim)``.

    Every ``a`` is on the record's decimation grid (``trim + k·decimate``), so a segment keeps the
    samples the whole log's processing keeps.

    Raises:
        InputError: the kept range is not longer than ``budget`` (score it whole instead).
    """
    first, last = int(trim), int(n_samples) - int(trim)
    step = int(decimate)
    length = max(step, (int(budget) // segments) // step * step)
    if last - first <= length * segments:
        raise InputError(f"plan_segments: {last - first} kept samples fit the budget {budget}; score them whole")
    span = last - first - length
    out = []
    for k in range(segments):
        a = first + (int(round(k * span / (segments - 1))) // step) * step
        out.append((a, a + length))
    return out


def segment_parts(regressor: Regressor, store, spec: Preprocessing, dt: float, segments: list[tuple[int, int]],
                  trim: int, pooled: bool = False) -> list[NormalEquations]:
    """The normal equations of each segment of ``store`` (:class:`sysid.estimation.raw_store.RawStore`).

    Args:
        regressor: the columns summed; spec, dt: the candidate's preprocessing and sample time [s].
        segments: kept ranges from :func:`plan_segments`; trim: the record's first kept index.
        pooled: each segment's sums over all joints as one row (what a total score needs).

    Returns:
        One :class:`NormalEquations` per segment, in time order. Segments whose margins overlap
        are processed as one window (their samples within 1e-6 of the whole log's processing
        either way).
    """
    margin = settle_samples(spec, dt, residual=MARGIN_RESIDUAL)
    joints = tuple(regressor.robot.joints)
    out = []
    for group in _overlapping(segments, margin):
        lo, hi = max(0, group[0][0] - margin), min(store.n_samples, group[-1][1] + margin)
        block = store.rows(lo, hi)
        if block.names != joints:
            raise InputError(f"segment_parts: the store holds {block.names}, the regressor {joints}")
        pieces = chunk_parts(regressor, block.t, block.q, block.dq, block.tau, spec, dt,
                             Window(lo, hi, group[0][0], group[-1][1]), trim, step=scoring_step(spec, dt),
                             ranges=group, pooled=pooled)
        out.extend(part for _, part in pieces)
    return out


def segment_span(n_samples: int, spec: Preprocessing, dt: float, segments: list[tuple[int, int]]) -> int:
    """The samples the windows of :func:`segment_parts` over ``segments`` hold: each group of
    overlapping segments once, with its margins (what the log holds of them)."""
    margin = settle_samples(spec, dt, residual=MARGIN_RESIDUAL)
    return sum(min(int(n_samples), group[-1][1] + margin) - max(0, group[0][0] - margin)
               for group in _overlapping(segments, margin))


def _overlapping(segments: list[tuple[int, int]], margin: int) -> list[list[tuple[int, int]]]:
    """The segments in groups whose windows (``margin`` either side, within the record) overlap:
    each group is processed as one window, its samples between the segments left out of the sums."""
    groups: list[list[tuple[int, int]]] = []
    for a, b in segments:
        if groups and a - margin < groups[-1][-1][1] + margin:
            groups[-1].append((a, b))
        else:
            groups.append([(a, b)])
    return groups
