"""How much data each ``sysid bench`` measurement uses: :class:`BenchSizes`, and its scaling by
``SYSID_BENCH_SCALE`` (:func:`sizes_from_env`) for tests that must run in seconds."""

from __future__ import annotations

import os
from dataclasses import dataclass, replace

from sysid.errors import InputError

__all__ = ["BenchSizes", "sizes_from_env"]


@dataclass(frozen=True)
class BenchSizes:
    """How much data each measurement uses (seconds of 1 kHz log) and how often it repeats.

    Attributes:
        accumulate_s: log for the regressor accumulation and the QP.
        replay_s: log for the observer replay.
        sim_s: simulated time (>= 2.5 s: the reference ramps up and down over 1 s).
        fit_s: log for the fit time (60 s at scale 1).
        memory_s: log for the peak-memory fit (1 h at scale 1).
        memory_long_s: the longer log its growth is measured on (4 h at scale 1).
        choice_s: logs the defaults' cost is measured on (the first one only with quick).
        record_s: the short and the long design recorded for the recorder's peak RSS (not with quick).
        excite_s: the design written at 1 kHz and at 100 Hz (300 s at scale 1).
        methods_s: the simulated recording the estimation methods are timed on (100 Hz log).
        repeats: timings per measurement (the minimum is kept).
        scale: the factor these sizes were scaled by (1 = the documented sizes).
    """

    accumulate_s: float = 20.0
    replay_s: float = 20.0
    sim_s: float = 5.0
    fit_s: float = 60.0
    memory_s: float = 3600.0
    memory_long_s: float = 14400.0
    choice_s: tuple[float, ...] = (12.0, 60.0, 300.0)
    record_s: tuple[float, float] = (60.0, 600.0)
    excite_s: float = 300.0
    methods_s: float = 24.0
    repeats: int = 3
    scale: float = 1.0

    def __post_init__(self) -> None:
        for name in ("accumulate_s", "replay_s", "fit_s", "memory_s", "memory_long_s", "excite_s"):
            if not (getattr(self, name) >= 1.0):
                raise InputError(f"bench size {name} must be >= 1 s, got {getattr(self, name)!r}")
        if not self.sim_s >= 2.5:
            raise InputError(f"bench size sim_s must be >= 2.5 s, got {self.sim_s!r}")
        if not (len(self.record_s) == 2 and 0.0 < self.record_s[0] < self.record_s[1]):
            raise InputError(f"bench size record_s must be (short, long) seconds with 0 < short < long, got {self.record_s!r}")
        if not self.memory_long_s > self.memory_s:
            raise InputError(f"bench size memory_long_s ({self.memory_long_s!r}) must exceed memory_s ({self.memory_s!r})")
        if int(self.repeats) < 1:
            raise InputError(f"--repeats must be >= 1, got {self.repeats!r}")

    def scaled(self, factor: float) -> BenchSizes:
        """Every size times ``factor`` (in (0, 1]), kept above the minimum each needs."""
        if not (0.0 < factor <= 1.0):
            raise InputError(f"SYSID_BENCH_SCALE must be in (0, 1], got {factor!r}")
        return replace(self, accumulate_s=max(1.0, self.accumulate_s * factor), replay_s=max(1.0, self.replay_s * factor),
                       sim_s=max(2.5, self.sim_s * factor), fit_s=max(1.0, self.fit_s * factor),
                       memory_s=max(1.0, self.memory_s * factor),
                       memory_long_s=max(4.0, self.memory_long_s * factor),
                       choice_s=tuple(max(2.0, s * factor) for s in self.choice_s),
                       record_s=(max(8.0, self.record_s[0] * factor), max(16.0, self.record_s[1] * factor)),
                       excite_s=max(8.0, self.excite_s * factor), methods_s=max(4.0, self.methods_s * factor),
                       scale=self.scale * factor)


def sizes_from_env(repeats: int = 3) -> BenchSizes:
    """The documented sizes, scaled by ``SYSID_BENCH_SCALE`` when it is set."""
    sizes = BenchSizes(repeats=repeats)
    text = os.environ.get("SYSID_BENCH_SCALE", "").strip()
    if not text:
        return sizes
    try:
        factor = float(text)
    except ValueError:
        raise InputError(f"SYSID_BENCH_SCALE must be a number in (0, 1], got {text!r}") from None
    return sizes.scaled(factor)
