"""The delay of the torque channel behind the kinematics, chosen from the training data (``sysid fit --delay``).

Drives report averaged current (an EPOS's first-order low-pass delays slow signals by its time
constant) and logs stamp channels at different points of the loop, so the torque at t may
belong to the state at ``t − d``. ``--delay auto`` (the default) estimates one delay ``d`` for
the training logs (one sensor chain) by maximising the cross-validated fit:

* each candidate delay is scored like a (cut-off, prior) candidate of
  :mod:`sysid.estimation.option_choice`, on the same kept samples and folds, at the chosen
  cut-off and prior: the kinematics delayed by d before filtering
  (:class:`~sysid.signals.filtering.Preprocessing`'s ``delay_s``, sub-sample by cubic
  interpolation), the folds' QP fits and the held-out RMSE against the raw measured torque
  (never shifted, so every candidate is judged on the same measurement and its noise), fold by
  fold (:func:`sysid.estimation.select.cv_fold_ssr`);
* the search (:func:`search_delay`): 0 (its pooled score is the cut-off choice's) and ±h
  (h = 2 ms, a fifth of a sample at 100 Hz); it stops there when 0 is best and the parabola through the three
  mean squares promises less than :data:`EARLY_STOP_GAIN` (0.1 %); else it steps outward by h
  while an end point is best (to :data:`SEARCH_LIMIT_S`), then refines the parabola around the
  best point (and stops when 0 is best and the parabola's minimum scores worse than it: the
  curve is not the parabola there, and the next points would only close in on 0), at most
  :data:`MAX_EVALUATIONS` scores in all (each a pass over the scoring subset, at most 6 000 kept
  samples);
* the best delay is kept only when (:func:`keep_delay`) its pooled score beats no delay's by more
  than the choice's tie tolerance (:data:`sysid.estimation.select.TIE_TOLERANCE`) **and** it
  scores better than no delay on every held-out fold (no delay's folds scored for that test); else
  the fit uses 0 and params.json says why. The fit, the validation files and the report then use
  that delay.

Why every fold (measured, ``python -m tests.delay_table sim|kinova current|kinova sensor``): a
lag of the sensor chain delays every part of the data alike, so each held-out fold gains. On
simulated ever6 with a 2 ms current lag (100 Hz log, AR(1) noise 0.9) the best delay, 2.079 ms,
gains 2.0–3.0 % on each of the 4 folds (1 kHz log: 1.425 ms, 0.3–2.5 % on each of 4). On the
Kinova Gen3 logs the search runs to −10 ms (the current leading) on a pooled gain of 1.1 %
(current) and 3.7 % (sensors) that comes from one training file: the other files score worse
(2 of 3 folds better; 1 of 2), and the held-out runs agree with them (30.57 % against 30.13 %
with no delay, 20.50 % against 20.38 %). A paired significance test (the mean per-fold gain of the mean
square over k standard errors) separates these cases too (t = 10.8 and 3.0 for the lags, 1.2 and
0.8 on the Kinova logs), but with 2 to 4 folds its k is a guess; every fold better is a rule one
can state. Undelayed ever6 logged at 1 kHz is the one measured case where the fold test decides
alone: its best delay, −0.58 ms, gains 0.24 % pooled, above the tie tolerance, but on 3 of 4
folds (t = 1.5): not kept; validation 0.08471 N·m without it against 0.08468 N·m with it.
A physical bound (d ≥ 0: averaged current lags) was not used: logging at 1 kHz puts the best
delay of an undelayed simulation at −0.6 ms (the drives hold the torque over each 1 ms tick, so
the motion follows the sampled torque half a tick late), a misalignment the fit sees as well.

Assumptions: one constant delay for every joint and every training and validation log, the
torque channel lagging (d > 0) or leading (d < 0) positions and velocities alike.

What the estimate includes: every lag between the torque and the kinematics the fit sees, not only
the sensor's (with a 2 ms lag, whose 0 Hz group delay is 2.041 ms, a 1 kHz log gives 1.425 ms: the
lag's delay plus that half tick). The first step h is 2 ms at any rate: at 100 Hz a sample's
10 ms bracket scored 4 to 5 times worse than 0 and its parabola put a minimum at −1.2 ms worth
16 % that scored worse than none, then refined twice more towards 0 (the Panda bench's log, no
lag). Measured with h = 2 ms (100 Hz logs): the MuJoCo UR5 stops after the bracket (0.0015 %
predicted); the Panda bench log refines once (−0.24 ms, worse than none) and stops; ever6 with the
2 ms lag finds 2.073 ms (2.079 ms with h = 10 ms), without it keeps none. The early stop's price:
the parabola over ±h underestimates a real gain, and a gain grows with the square of the delay,
so lags well under h are not searched for: within the half millisecond the estimate is asked to
reach anyway.

Why ``auto`` is the default (measured 2026-12-22, ``python -m tests.delay_table sim [0]``, ``kinova
current|sensor``, ``mujoco``, ``cost``): with a 2 ms current lag it finds 2.073 ms (0.03 ms from the
lag's delay) and validates at 0.0852 N·m, the true parameters' error on the same samples (0.0878 N·m
without a delay); without a lag it keeps none and the fit is the one ``off`` gives (0.0856 N·m, 1.02×
the noise floor, with AR(1) noise; 1.01× with white noise); on both Kinova logs and the MuJoCo UR5 it
keeps none with the Euclidean prior (held-out 30.13 % and 20.38 %, UR5 0.02197 N·m, as ``off``);
with the entropic prior the one-way Kinova runs call for (:mod:`sysid.estimation.entropic_choice`:
8 Hz on the torque-sensor logs) it keeps −10 ms there, better on both held-out files, and the
validation runs agree (13.51 % against 14.74 % without); none on the current logs. Its cost on the bench's
60 s, 1 kHz, 12-joint ever6 log: 2 scoring passes (±h), 0.18–0.25 s of a 2.0–3.9 s default fit in
the same run (+6–11 %; one BLAS thread, 2 cores at load average 2.5–4); interleaved runs of the
fit with ``auto`` and ``off``, best of 3 each, ranged from 0.54× to 1.48× in wall time (the
machine's other load decides) and 0.97× to 1.12× in CPU time with one BLAS thread.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

from sysid.errors import InputError
from sysid.estimation.cv_subset import segment_parts
from sysid.estimation.option_choice import cv_folds, scoring_plans
from sysid.estimation.passes import FoldGroups, Passes, cv_chunk
from sysid.estimation.select import TIE_TOLERANCE, cv_fold_ssr, pooled_rmse
from sysid.regressor.normal_equations import POOLED
from sysid.regressor.regressor import Regressor
from sysid.signals.delay import MAX_DELAY_S

__all__ = ["DelayChoice", "EARLY_STOP_GAIN", "MAX_EVALUATIONS", "SEARCH_LIMIT_S", "choose_delay", "given_delay",
           "keep_delay", "parabola_at", "parse_delay", "predicted_gain", "search_delay", "vertex"]

#: The largest delay [s] ``--delay auto`` tries, either way.
SEARCH_LIMIT_S = 0.02
#: The first step [s] of the search, whatever the sample time (the shift is sub-sample: at 100 Hz a
#: sample's 10 ms bracket is so wide that its parabola misjudges the curve near 0).
STEP_S = 0.002
#: Scoring passes the search makes at most (each over the scoring subset of the training data).
MAX_EVALUATIONS = 7
#: Refinement stops when the parabola's vertex moves less than this [s] from the best point.
RESOLUTION_S = 2e-5
#: The search stops after its first bracket (0, ±h) when the parabola through their mean squares
#: predicts a gain below this at its minimum: half the tie tolerance, a margin for the parabola's
#: model error over the bracket.
EARLY_STOP_GAIN = 0.5 * TIE_TOLERANCE


def parse_delay(text: str | float) -> float | str:
    """``auto``, ``off`` (0) or a delay in seconds [s], |delay| <= MAX_DELAY_S.

    Raises:
        InputError: anything else.
    """
    if isinstance(text, str):
        word = text.strip().lower()
        if word in ("auto", "off"):
            return word
        try:
            value = float(word)
        except ValueError:
            value = math.nan
    else:
        value = float(text)
    if not (math.isfinite(value) and abs(value) <= MAX_DELAY_S):
        raise InputError(f"--delay {str(text)[:24]}: expected auto, off or a delay in seconds within "
                         f"±{MAX_DELAY_S:g} s (the torque behind the kinematics); e.g. --delay 0.002")
    return value


@dataclass(frozen=True)
class DelayChoice:
    """A delay [s] to fit with and its record for params.json (``fit.delay``)."""

    delay_s: float
    record: dict

    def __post_init__(self) -> None:
        if not (math.isfinite(self.delay_s) and abs(self.delay_s) <= MAX_DELAY_S):
            raise InputError(f"delay {self.delay_s!r} s: expected a finite delay within ±{MAX_DELAY_S:g} s")


def vertex(points: list[tuple[float, float]]) -> float | None:
    """Abscissa of the minimum of the parabola through three (x, y) points, x0 < x1 < x2 (None: not convex)."""
    (x0, y0), (x1, y1), (x2, y2) = points
    if not x0 < x1 < x2:
        raise InputError(f"vertex: expected increasing abscissae, got {x0!r}, {x1!r}, {x2!r}")
    slope_left, slope_right = (y1 - y0) / (x1 - x0), (y2 - y1) / (x2 - x1)
    if not slope_right > slope_left:  # a line or a maximum: no minimum to go to
        return None
    # the parabola's slope is slope_left at (x0 + x1)/2 and slope_right at (x1 + x2)/2: zero in between
    return 0.5 * (x0 + x1) - slope_left * 0.5 * (x2 - x0) / (slope_right - slope_left)


def parabola_at(points: list[tuple[float, float]], x: float) -> float:
    """The value at x of the parabola through three (x, y) points of distinct abscissae (Lagrange's form)."""
    total = 0.0
    for i, (xi, yi) in enumerate(points):
        term = yi
        for j, (xj, _) in enumerate(points):
            if j != i:
                term *= (x - xj) / (xi - xj)
        total += term
    return total


def predicted_gain(points: list[tuple[float, float]]) -> float | None:
    """Relative RMSE gain over the middle point that the parabola of the mean squares through three
    (delay, RMSE) points, x0 < x1 < x2, predicts at its minimum (None: no minimum between them)."""
    squares = [(x, y * y) for x, y in points]
    x = vertex(squares)
    if x is None or not points[0][0] < x < points[2][0]:
        return None
    low = parabola_at(squares, x)
    return 1.0 - math.sqrt(max(low, 0.0)) / points[1][1]


def search_delay(score: Callable[[list[float]], list[float | None]], step: float, limit: float = SEARCH_LIMIT_S,
                 budget: int = MAX_EVALUATIONS, resolution: float = RESOLUTION_S,
                 known: dict[float, float | None] | None = None, min_gain: float = 0.0) -> dict[float, float | None]:
    """The 1-D search of the delay minimising a score (a cross-validated RMSE; None: it failed).

    Args:
        score: delays [s] -> their scores (smaller is better) or None; called with the first
            bracket's delays at once (they can be computed in parallel), then one delay at a time.
        step: first bracket and outward step h [s], > 0.
        limit: largest |delay| tried [s].
        budget: most delays scored (>= 3), those in ``known`` included.
        resolution: refinement stops when the next point is closer than this [s] to one tried.
        known: delays already scored (e.g. 0, by the cut-off and prior choice).
        min_gain: stop after the first bracket when 0 scores best of the three and the parabola
            through them predicts less than this relative gain at its minimum (0: never stop there).

    The refinement also stops when 0 is the best point and the parabola's minimum scores worse.

    Returns:
        Every delay tried -> its score (0 first).
    """
    tried: dict[float, float | None] = dict(known or {})

    def value(d: float) -> float:
        got = tried.get(d)
        return math.inf if got is None else got

    def run(delays: list[float]) -> None:
        new = [d for d in dict.fromkeys(delays) if abs(d) <= limit + 1e-12 and d not in tried]
        new = new[:max(budget - len(tried), 0)]
        if new:
            tried.update(zip(new, score(new)))

    run([0.0, -step, step])
    bracket = [(d, tried.get(d)) for d in (-step, 0.0, step)]
    if min_gain > 0 and all(v is not None for _, v in bracket) and bracket[1][1] <= min(bracket[0][1], bracket[2][1]):
        gain = predicted_gain(bracket)  # type: ignore[arg-type]
        if gain is not None and gain < min_gain:
            return tried
    while len(tried) < budget:  # walk outward while the best point is an end of the bracket
        xs = sorted(tried)
        best = min(xs, key=value)
        nxt = xs[0] - step if best == xs[0] else (xs[-1] + step if best == xs[-1] else None)
        if nxt is None or abs(nxt) > limit + 1e-12 or not math.isfinite(value(best)):
            break
        run([nxt])
    while len(tried) < budget:  # parabolic refinement of the mean square around the best point
        xs = sorted(d for d in tried if tried[d] is not None)
        if not xs:
            break
        best = min(xs, key=value)
        k = xs.index(best)
        if k == 0 or k == len(xs) - 1:
            break
        x = vertex([(xs[i], value(xs[i]) ** 2) for i in (k - 1, k, k + 1)])
        if x is None or not xs[k - 1] < x < xs[k + 1] or min(abs(x - d) for d in tried) < resolution:
            break
        run([float(x)])
        if best == 0.0 and not value(float(x)) < value(0.0):
            break  # the parabola's minimum scores worse than no delay: the next would only close in on 0
    return tried


def keep_delay(without: list[tuple[float, int]], with_delay: list[tuple[float, int]],
               tolerance: float = TIE_TOLERANCE) -> tuple[bool, str]:
    """Whether a delay's cross-validated fit beats no delay's on every fold (the module's rule).

    Args:
        without, with_delay: each held-out fold's (residual sum of squares [N²·m²], equations)
            without the delay and with it, folds in the same order, on the same samples.
        tolerance: the pooled RMSE must be below ``(1 − tolerance)`` times no delay's.

    Returns:
        (keep, why): why in words, for params.json.

    Raises:
        InputError: the two lists hold different folds.
    """
    if len(without) != len(with_delay) or any(n0 != n1 for (_, n0), (_, n1) in zip(without, with_delay)):
        raise InputError(f"keep_delay: expected the same folds with and without the delay, got {len(without)} "
                         f"and {len(with_delay)} folds of {[n for _, n in without]} and {[n for _, n in with_delay]} "
                         "equations")
    better = sum(s1 < s0 for (s0, _), (s1, _) in zip(without, with_delay))
    gain = 1.0 - pooled_rmse(with_delay) / pooled_rmse(without)
    if gain <= tolerance:
        return False, f"{100 * gain:.3g} % better over all folds, within the {100 * tolerance:g} % tie tolerance"
    if better < len(without):
        return False, (f"{100 * gain:.3g} % better over all folds but better on {better} of {len(without)} "
                       "held-out folds only: not a delay of every part of the data")
    return True, f"{100 * gain:.3g} % better over all folds and better on each of the {len(without)} held-out folds"


def choose_delay(regressor: Regressor, view, bounds, base, files: list[Path], stores: list, settings, passes: Passes,
                 cutoff: float | None, prior: float, selection: dict,
                 score_without: float | None = None, workers: int = 1) -> DelayChoice:
    """``--delay auto``: the delay of the best cross-validated score, kept by :func:`keep_delay` (see the module).

    Args:
        regressor, view, bounds, base: the fit's regressor, its view of the accumulated sums, bounds, base.
        files, stores: the training files and their decoded copies.
        settings: the fit's settings; passes: its passes (their delay is left at the choice).
        cutoff, prior: the chosen cut-off (None: the settings') and prior weight.
        selection: the cut-off and prior choice's record (its scoring trim and segments).
        score_without: no delay's pooled score when the cut-off and prior choice made it (the same
            samples, folds and fits), else None. Given, the first bracket scores ±h only, and no
            delay's folds are scored only if a delay is to be tested against them.
        workers: processes for the first bracket's passes (±h at once: this process and one forked
            worker, whose folds' residuals come back); the later passes run one at a time here.
            1 where another process uses the other core (the fit's pass beside the delay's
            choice, :mod:`sysid.estimation.pipeline`).
    """
    from sysid.threads import blas_threads

    score = _fold_scorer(regressor, view, bounds, base, files, stores, settings, passes, cutoff, prior, selection)
    n_folds = 0
    per_fold: dict[float, list[tuple[float, int]]] = {}

    def scores(delays: list[float]) -> list[float | None]:
        nonlocal n_folds
        with blas_threads(1):  # ~100-parameter QPs: one BLAS thread is faster, and never spins against the others
            if workers > 1 and len(delays) > 1 and passes.executor is None:
                from sysid.threads import fork_map

                got = fork_map(score, delays, workers, in_child=passes.quiet.set)
            else:
                got = [score(d) for d in delays]
        n_folds = max([n_folds] + [k for k, _ in got])
        per_fold.update((d, f) for d, (_, f) in zip(delays, got) if f is not None)
        return [None if f is None else pooled_rmse(f) for _, f in got]

    step = STEP_S
    try:
        tried = search_delay(scores, step, known=None if score_without is None else {0.0: score_without},
                             min_gain=EARLY_STOP_GAIN)
        ok = {d: v for d, v in tried.items() if v is not None}
        if ok and min(ok, key=lambda d: ok[d]) != 0.0 and 0.0 not in per_fold:
            scores([0.0])  # no delay's folds, for the test of the best delay against them
    finally:
        passes.delay_s = None
    base_score = tried.get(0.0)
    record: dict = {"how": "auto", "step_s": step, "search_limit_s": SEARCH_LIMIT_S, "folds": n_folds,
                    "scores_rmse_Nm": {f"{d:.6g}": v for d, v in sorted(tried.items())},
                    "fold_rmse_Nm": {f"{d:.6g}": [math.sqrt(s / n) for s, n in f] for d, f in sorted(per_fold.items())},
                    "score_without_rmse_Nm": base_score, "tie_tolerance": TIE_TOLERANCE}
    if n_folds < 2 or base_score is None or not ok:
        return DelayChoice(0.0, {**record, "delay_s": 0.0, "score_with_rmse_Nm": base_score,
                                 "reason": "too few folds (or failed fits) to cross-validate a delay: none used"})
    best = min(ok, key=lambda d: ok[d])
    record["best_delay_s"], record["best_score_rmse_Nm"] = best, ok[best]
    if best == 0.0:
        gain = predicted_gain([(d, tried[d]) for d in (-step, 0.0, step)]) if len(ok) == 3 == len(tried) else None
        return DelayChoice(0.0, {**record, "delay_s": 0.0, "score_with_rmse_Nm": base_score,
                                 "reason": f"no delay scores best of the {len(ok)} tried ({base_score:.4g} N·m)" + (
                                     "" if gain is None else f"; the parabola through 0 and ±{1e3 * step:.3g} ms "
                                     f"predicts {100 * gain:.2g} % better at most, below {100 * EARLY_STOP_GAIN:g} %: "
                                     "the search stopped there") + "; none used"})
    if 0.0 not in per_fold:
        return DelayChoice(0.0, {**record, "delay_s": 0.0, "score_with_rmse_Nm": base_score,
                                 "reason": "the fits without a delay failed on a fold: none used"})
    keep, why = keep_delay(per_fold[0.0], per_fold[best])
    if keep:
        edge = " (at the search limit: the delay may be longer)" if abs(best) >= SEARCH_LIMIT_S - 1e-12 else ""
        return DelayChoice(best, {**record, "delay_s": best, "score_with_rmse_Nm": ok[best],
                                  "reason": f"cross-validated RMSE {ok[best]:.4g} N·m with a delay of "
                                            f"{1e3 * best:.3g} ms against {base_score:.4g} N·m without{edge}: {why}"})
    return DelayChoice(0.0, {**record, "delay_s": 0.0, "score_with_rmse_Nm": base_score,
                             "reason": f"the best delay tried ({1e3 * best:.3g} ms, {ok[best]:.4g} N·m against "
                                       f"{base_score:.4g} N·m without): {why}; none used"})


def _fold_scorer(regressor: Regressor, view, bounds, base, files: list[Path], stores: list, settings,
                 passes: Passes, cutoff: float | None, prior: float, selection: dict):
    """delay [s] -> (folds, each held-out fold's (residual sum of squares, equations) or None when a
    fit failed or there are fewer than 2 folds): one pass over the choice's scoring samples."""
    common_trim = selection.get("common_trim_s")
    plans = selection["segments"] if "segments" in selection else scoring_plans(files, stores, passes, cutoff)[0]
    options = replace(settings.options, prior=prior, weighting="none")

    def score(delay: float) -> tuple[int, list[tuple[float, int]] | None]:
        passes.delay_s = delay
        parts_by_file = []
        for path, store, plan in zip(files, stores, plans):
            spec, dt = passes.spec(path, cutoff, common_trim), passes.dts[path]
            if plan is None:
                parts = FoldGroups()
                passes.normal_equations(path, cutoff, store=store, trim_s=common_trim, parts=parts, report=False, scoring=True,
                                        pool=False, part_size=cv_chunk(store.n_samples, spec, dt)
                                        if settings.chunk is None else None)
            else:
                parts = segment_parts(passes.accumulated, store, spec, dt, [tuple(ab) for ab in plan],
                                      spec.trim_samples(dt), pooled=True)
            parts_by_file.append(parts)
        folds = [f if f.joints == (POOLED,) else f.pooled() for f in cv_folds(parts_by_file)]
        if len(folds) < 2:
            return len(folds), None
        try:
            return len(folds), cv_fold_ssr(regressor, [view(f) for f in folds], bounds, options, base, prior)
        except InputError:  # folds too short to fit: no delay can be cross-validated (the fit itself goes on)
            return len(folds), None

    return score


def given_delay(delay: float | str) -> DelayChoice:
    """The record of a delay the user gave (a number, or ``off``)."""
    value = 0.0 if delay == "off" else float(delay)
    return DelayChoice(value, {"how": "off" if delay == "off" else "given", "delay_s": value,
                               "reason": "--delay off: none" if delay == "off" else "given with --delay"})
