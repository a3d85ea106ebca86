"""Validation of identified models: observer replays and the paper's interaction scenarios."""

from __future__ import annotations

from sysid.validation.replay import estimate_delay, replay_dataset, run_replay
from sysid.validation.scenario_io import run_scenario_command, scenario_dataset
from sysid.validation.scenarios import SCENARIOS, ScenarioResult, ScenarioSpec, run_scenario

__all__ = [
    "SCENARIOS", "ScenarioResult", "ScenarioSpec", "estimate_delay", "replay_dataset", "run_replay",
    "run_scenario", "run_scenario_command", "scenario_dataset",
]
