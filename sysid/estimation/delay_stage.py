"""The delay's stage of a fit: the torque's delay chosen at the chosen options, and the fit's pass beside it.

:func:`choose_delay_at` searches the delay (:mod:`sysid.estimation.delay_choice`) at the cut-off and
prior the cross-validation chose. Most logs keep none, and then the fit's pass at no delay, the one
an explicit fit makes, is already the fit's: where every training file is one block and a core is
spare (:func:`beside_the_delay`), it runs meanwhile (:func:`without_delay_meanwhile`), in the
candidates' kept worker (:class:`sysid.threads.Spare`, whose heap is warm) or a new fork, and is
used when no delay is kept, ended unused when one is.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from pathlib import Path

from sysid.estimation.option_choice import Choice
from sysid.estimation.passes import Passes
from sysid.estimation.settings import FitSettings
from sysid.progress import say_finding
from sysid.regressor.regressor import Regressor

__all__ = ["beside_the_delay", "choose_delay_at", "undelayed_passes", "without_delay_meanwhile"]


def choose_delay_at(regressor: Regressor, view, bounds, base, train_files: list[Path], stores: list,
                    settings: FitSettings, passes: Passes, choice: Choice, same_columns: bool, progress,
                    workers: int = 1) -> None:
    """The torque channel's delay (:mod:`sysid.estimation.delay_choice`): searched under ``--delay auto``
    at the chosen cut-off and prior (its first bracket over ``workers`` processes), else the one
    given; set on ``passes`` (the fit's and the validation files' passes) and recorded in
    ``choice.selection["delay"]``."""
    from sysid.estimation.delay_choice import choose_delay, given_delay

    # no delay's pooled score is the chosen pair's, when its folds were scored with these columns
    # the delay is scored with the Euclidean prior (its weights share one eigen-decomposition per fold):
    # at the chosen weight, or, when the entropic prior was chosen, the Euclidean table's best at that cut-off
    weight = choice.prior if choice.delay_prior is None else choice.delay_prior
    without = choice.table.get((choice.cutoff, weight)) if same_columns else None
    delay = (choose_delay(regressor, view, bounds, base, train_files, stores, settings, passes, choice.cutoff,
                          weight, choice.selection, without, workers) if settings.delay == "auto"
             else given_delay(settings.delay))
    passes.delay_s = delay.delay_s
    choice.selection["delay"] = delay.record
    if settings.delay == "auto":
        say_finding(f"delay of the torque behind the kinematics: {1e3 * delay.delay_s:.3g} ms; "
                    f"{delay.record['reason']}", progress)


def beside_the_delay(settings: FitSettings, workers: int, passes: Passes, one_block: bool) -> bool:
    """Whether the fit's pass runs beside the delay's choice: under ``--delay auto``, with a core to
    spare and every file decoded already into one block (``one_block``: its pass is one process). The
    choice keeps no delay on most logs, and the fit's pass then takes no wall time beyond the
    delay's passes. A longer file's pass spreads over the cores itself, so it waits for the delay."""
    return settings.delay == "auto" and workers >= 2 and passes.executor is None and one_block


def undelayed_passes(fit_passes: Callable[[float | None], list], passes: Passes) -> Callable[[float | None], tuple]:
    """``fit_passes`` at no delay, for a worker (or, where the platform cannot fork, this process at
    ``result()``): its result is (the passes' sums, the progress calls they made, for the parent to
    make: the worker's own would go to its copy of the progress state). What it sets on ``passes``
    (the delay, the progress, a candidate worker's silence) it restores."""

    def undelayed(cutoff: float | None) -> tuple[list, list]:
        said: list[tuple] = []
        delay, progress, quiet = passes.delay_s, passes.progress, passes.quiet.is_set()
        passes.delay_s = 0.0
        passes.quiet.clear()
        if progress is not None:
            passes.progress = lambda *call: said.append(call)
        try:
            return fit_passes(cutoff), said
        finally:
            passes.delay_s, passes.progress = delay, progress
            if quiet:
                passes.quiet.set()

    return undelayed


@contextlib.contextmanager
def without_delay_meanwhile(undelayed: Callable[[float | None], tuple], cutoff: float | None, spare,
                            workers: int):
    """``undelayed(cutoff)`` beside the delay's choice (:func:`beside_the_delay`: where ``spare`` is
    given), yielded as a :class:`sysid.threads.Background`: in the candidates' kept worker
    (:class:`sysid.threads.Spare`), else in a new fork (:func:`sysid.threads.fork_background`);
    None where it does not run beside. It is ended, unused, when a delay is kept."""
    from sysid.threads import fork_background

    if spare is None:
        yield None
        return
    background = spare.start(cutoff) if spare.forked else fork_background(lambda: undelayed(cutoff), workers)
    with background:
        yield background
