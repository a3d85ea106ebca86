"""Writing a scenario's log as a dataset (MCAP) and summarising it."""

from __future__ import annotations

import math
from dataclasses import asdict
from pathlib import Path

from sysid.validation.scenarios import ScenarioResult, ScenarioSpec, run_scenario

__all__ = ["scenario_dataset", "run_scenario_command"]


def scenario_dataset(result: ScenarioResult):
    """The scenario's log as a :class:`sysid.dataset.Dataset` (reference = the admittance's command)."""
    from sysid.dataset import Dataset

    log = result.log
    meta = {"source": "scenario", "scenario": asdict(result.spec), "metrics": result.metrics,
            "period_s": float(log.t[1] - log.t[0]) if len(log.t) > 1 else None,
            "admitted_joints": [result.joints[i] for i in log.admitted]}
    return Dataset(t=log.t - log.t[0], q=log.q, dq=log.dq, current=log.current, tau=log.tau_motor, names=result.joints,
                   metadata=meta, q_ref=log.q_cmd, dq_ref=log.dq_cmd, tau_ext_true=log.tau_ext_true,
                   tau_ext_est=log.tau_ext_est)


def run_scenario_command(spec: ScenarioSpec, output: str | Path | None, force: bool = False) -> dict:
    """What ``sysid scenario`` runs: simulate, check the clearance, write the MCAP, return the metrics.

    Raises:
        LimitViolationError: the arms collide (sysid.validation.scenario_clearance) and ``force``
            is False; nothing is written.
    """
    from sysid.collision.clearance import clearance_refusal
    from sysid.validation.scenario_clearance import scenario_clearance
    from sysid.dataset import write_dataset

    result = run_scenario(spec)
    summary = {"scenario": spec.name, "robot": spec.robot, "model": spec.model, **result.metrics,
               "warnings": list(result.warnings), "duration_s": float(result.log.t[-1] - result.log.t[0])}
    clearance = scenario_clearance(result)
    if clearance is not None:
        summary["clearance"] = clearance.to_dict()
        if not clearance.ok and not force and output is not None:
            raise clearance_refusal(clearance, f"scenario {spec.name} on {spec.robot!r}", "pass --force to write it")
    if output is not None:
        write_dataset(scenario_dataset(result), output)
        summary["output"] = str(output)
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in summary.items()}
