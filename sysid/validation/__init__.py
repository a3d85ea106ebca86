"""Validation of identified models: observer replays (the paper's interaction scenarios are in :mod:`sysid.scenarios`)."""

from __future__ import annotations

from sysid.validation.replay import estimate_delay, replay_dataset, run_replay

__all__ = ["estimate_delay", "replay_dataset", "run_replay"]
