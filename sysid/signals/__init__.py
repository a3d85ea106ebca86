"""Signal preprocessing: zero-phase filtering, differentiation, chunked windows, period averaging."""

from __future__ import annotations

from sysid.signals.filtering import Preprocessing, differentiate, lowpass, settle_samples
from sysid.signals.windows import RegressionSamples, Window, plan_windows, process_window

__all__ = [
    "Preprocessing", "RegressionSamples", "Window", "differentiate", "lowpass", "plan_windows",
    "process_window", "settle_samples",
]
