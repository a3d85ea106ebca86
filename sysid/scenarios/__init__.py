"""Interaction scenarios: the paper's experiments (range switching α, handshake, hug), one module each.

A scenario module declares one :class:`Scenario`: its setup (options with defaults and ranges,
durations, the demo's runs), its run (the 10 ms loop of :mod:`sysid.runtime` on the simulated
robot, :mod:`sysid.scenarios.harness`) and metrics, its goal (a run that misses it is never
reported as success), its figures and its report section. :mod:`sysid.scenarios.registry`
lists them; ``sysid scenario``, the demo and the report iterate over it. Which joints a
scenario uses on a robot is in :mod:`sysid.scenarios.robot_joints`.
"""

from __future__ import annotations

from sysid.scenarios.registry import (demo_runs, figure_ids, get_scenario, register, registered, scenario_names,
                                      scenario_options, unregister)
from sysid.scenarios.run import run_scenario, run_scenario_command, scenario_clearance, scenario_dataset
from sysid.scenarios.spec import (MAX_DURATION_S, PERIOD, Goal, Scenario, ScenarioOption, ScenarioResult,
                                  ScenarioSpec)

__all__ = [
    "Goal", "MAX_DURATION_S", "PERIOD", "Scenario", "ScenarioOption", "ScenarioResult", "ScenarioSpec", "demo_runs",
    "figure_ids", "get_scenario", "register", "registered", "run_scenario", "run_scenario_command",
    "scenario_clearance", "scenario_dataset", "scenario_names", "scenario_options", "unregister",
]
