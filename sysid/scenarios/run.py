"""Running a registered scenario: its goal checked, its log as a dataset (MCAP), its clearance, its summary."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from typing import Any

from sysid.scenarios.registry import get_scenario
from sysid.scenarios.spec import ScenarioResult, ScenarioSpec

__all__ = ["run_scenario", "run_scenario_command", "scenario_clearance", "scenario_dataset"]


def run_scenario(spec: ScenarioSpec) -> ScenarioResult:
    """Run one scenario and check its goal (``result.goal``; None when the setting has none)."""
    scenario = get_scenario(spec.name)
    result = scenario.run(spec)
    return replace(result, goal=scenario.goal(spec, result.metrics))


def scenario_dataset(result: ScenarioResult):
    """The scenario's log as a :class:`sysid.dataset.Dataset` (reference = the admittance's command).

    The metadata holds the spec (``scenario``), the metrics, the goal, the period and the admitted joints.
    """
    from sysid.dataset import Dataset

    log = result.log
    meta = {"source": "scenario", "scenario": result.spec.as_dict(), "metrics": result.metrics,
            "goal": None if result.goal is None else result.goal.to_dict(),
            "period_s": float(log.t[1] - log.t[0]) if len(log.t) > 1 else None,
            "admitted_joints": [result.joints[i] for i in log.admitted]}
    return Dataset(t=log.t - log.t[0], q=log.q, dq=log.dq, current=log.current, tau=log.tau_motor, names=result.joints,
                   metadata=meta, q_ref=log.q_cmd, dq_ref=log.dq_cmd, tau_ext_true=log.tau_ext_true,
                   tau_ext_est=log.tau_ext_est)


def scenario_clearance(result: ScenarioResult) -> Any:
    """The clearance of a run (:func:`sysid.collision.scenario.scenario_clearance`) with the scenario's
    environment (the hug's body, an intended contact); None without its robot."""
    from sysid.collision.scenario import scenario_clearance as clearance

    environment = get_scenario(result.spec.name).environment
    shapes, intended = environment(result.spec) if environment is not None else ([], [])
    return clearance(result, shapes, intended)


def run_scenario_command(spec: ScenarioSpec, output: str | Path | None, force: bool = False) -> dict:
    """What ``sysid scenario`` runs: simulate, check the goal and the clearance, write the MCAP, return the figures.

    The summary's ``goal`` says whether the run met its goal (``met``); the caller reports a
    missed goal as a failure (the file is still written: it is the evidence).

    Raises:
        LimitViolationError: the arms collide (sysid.collision.scenario_clearance) and ``force``
            is False; nothing is written.
    """
    from sysid.collision.clearance import clearance_refusal
    from sysid.dataset import write_dataset

    result = run_scenario(spec)
    summary = {"scenario": spec.name, "robot": spec.robot, "model": spec.model, **result.metrics,
               "goal": None if result.goal is None else result.goal.to_dict(),
               "warnings": list(result.warnings), "duration_s": float(result.log.t[-1] - result.log.t[0])}
    clearance = scenario_clearance(result)
    if clearance is not None:
        summary["clearance"] = clearance.to_dict()
        if clearance.collides and not force and output is not None:
            raise clearance_refusal(clearance, f"scenario {spec.name} on {spec.robot!r}", "pass --force to write it")
    if output is not None:
        write_dataset(scenario_dataset(result), output)
        summary["output"] = str(output)
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in summary.items()}
