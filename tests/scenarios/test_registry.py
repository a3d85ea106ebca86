"""The worked example of the scenario registry: a fourth scenario, defined here and registered at
run time, runs through the registry, is a choice of ``sysid scenario`` with its own flag, gets a
report section and a demo run, with no edit anywhere else; a run that misses its goal exits 3.

Places touched to add a scenario, counted as the files (and edit sites) outside the scenario's own
code, figures and tests: on main 7 files, 14 sites — validation/scenarios.py (SCENARIOS,
MIN_DURATION_S, the ScenarioSpec field and its check, the dispatch dict), report/scenario_runs.py
(scenario_key), report/sections_runtime.py (scenario_sections), report/sections.py (FIGURE_IDS),
report/demo.py (SCENARIO_RUNS, _QUICK_DURATION_S), cli/runtime_cmds.py (the flag, the NAME help,
the ScenarioSpec call) and collision/scenario.py (its environment). Now 1 file, 1 site: the line
in ``registry._BUILTIN`` beside the new module; 0 for a scenario registered at run time, as here.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from sysid.errors import InputError
from sysid.scenarios import (Goal, Scenario, ScenarioOption, ScenarioResult, ScenarioSpec, demo_runs, figure_ids,
                             get_scenario, register, registered, run_scenario, scenario_names, unregister)
from sysid_cli.app import main

PUSH_S = 0.2  # the push starts after 20 control periods
K_ACTIVE = 20.0  # N·m/rad: the admittance's spring holding the joint against the push


class _Push:
    """A person pushing one joint with a constant torque from PUSH_S on."""

    def __init__(self, column: int, dof: int, torque: float) -> None:
        self.column, self.dof, self.value = column, dof, torque

    def torque(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        out = np.zeros(self.dof)
        out[self.column] = self.value if t >= PUSH_S else 0.0
        return out


def _run(spec: ScenarioSpec) -> ScenarioResult:
    from sysid.runtime.admittance import AdmittanceJoint
    from sysid.scenarios.harness import run_admitted, setup

    run = setup(spec)
    robot = run.robot
    name = robot.joints[-1]  # robot-agnostic: the last identified joint
    # a spring whichever way eq. 21 classifies the push (K_a = K_c), critically damped (eq. 24: B = 2√(M·K))
    joint = AdmittanceJoint(name, mass=0.05, b_slow=2.0, b_fast=2.0, k_active=K_ACTIVE, k_compliant=K_ACTIVE,
                            theta0_deg=50.0)
    column = robot.joints.index(name)
    duration = spec.duration or 3.0
    _, log, warnings = run_admitted(run, [joint], [name], {}, _Push(column, robot.dof, spec.push_nm), duration)
    late = log.t >= log.t[-1] - 1.0
    metrics = {"push_nm": spec.push_nm, "mean_tau_ext_est_late": float(np.mean(log.tau_ext_est[late, column])),
               "deflection_deg": float(np.degrees(log.q[-1, column]) - 50.0)}
    return ScenarioResult(spec, metrics, log, robot.joints, warnings, robot)


def _goal(spec: ScenarioSpec, metrics: dict) -> Goal:
    error = abs(metrics["mean_tau_ext_est_late"] - spec.push_nm) / spec.push_nm
    return Goal("relative error of the estimated push over the last second", error, 0.2, "<=",
                "the observer recovers a constant push")


STEADY = Scenario(name="steady", title="Steady hold with a constant push", summary="a constant push on one joint",
                  run=_run, goal=_goal, default_duration_s=3.0, quick_duration_s=1.5,
                  options=(ScenarioOption("push_nm", "float", 1.0, "steady: the push [N·m].", low=0.1, high=5.0,
                                          unit="N·m"),))


@pytest.fixture
def steady():
    register(STEADY)
    yield STEADY
    unregister("steady")


def test_the_builtin_scenarios_keep_their_names_keys_and_figures():
    assert scenario_names()[:3] == ("alpha", "handshake", "hug")
    assert [stem for stem, _, _ in demo_runs()][:6] == [
        "scenario_alpha_on", "scenario_alpha_off", "scenario_handshake_variable", "scenario_handshake_fixed",
        "scenario_hug_0.5", "scenario_hug_0.3"]
    assert figure_ids()[:9] == ("fig-alpha", "fig-handshake", "fig-handshake-phase", "fig-handshake-variable",
                                "fig-handshake-fixed", "fig-handshake-phase-change", "fig-hug-500mm",
                                "fig-hug-300mm", "fig-hug-compare")


def test_a_fourth_scenario_runs_through_the_registry_and_meets_its_goal(steady):
    assert "steady" in scenario_names() and registered()[-1] is steady
    result = run_scenario(ScenarioSpec(name="steady", model="truth", push_nm=1.5, duration=2.0))
    print(f"steady: estimated {result.metrics['mean_tau_ext_est_late']:.3f} N·m of 1.5, deflection "
          f"{result.metrics['deflection_deg']:.2f} deg")
    assert result.goal is not None and result.goal.met, result.goal.text()
    # the arm yields along the push (+q) against K_a: 1.5 N·m / 20 N·m/rad = 4.3 deg at equilibrium
    assert 0.0 < result.metrics["deflection_deg"] < 10.0
    assert ("scenario_steady_1", "steady", {}) in demo_runs()  # the demo would run it with its defaults


def test_the_cli_offers_it_with_its_flag_and_refuses_foreign_flags(steady, tmp_path, capsys):
    assert main(["scenario", "--help"]) == 0
    text = capsys.readouterr().out
    assert "steady" in text and "--push-nm" in text and "--target-width" in text
    out = tmp_path / "steady.mcap"
    assert main(["scenario", "steady", "--model", "truth", "--push-nm", "2", "--duration", "1.5", "-o", str(out),
                 "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["push_nm"] == 2.0 and summary["goal"]["met"] and out.is_file()
    assert main(["scenario", "steady", "--model", "truth", "--target-width", "0.3"]) == 2
    assert "not an option of scenario steady" in capsys.readouterr().err
    assert main(["scenario", "steady", "--model", "truth", "--push-nm", "9"]) == 2  # outside 0.1..5 N·m
    assert "--push-nm must be 0.1..5.0 N·m" in capsys.readouterr().err


def test_its_report_section_comes_from_the_registry(steady, tmp_path):
    from sysid.report.report import build_report

    out = tmp_path / "steady.mcap"
    assert main(["scenario", "steady", "--model", "truth", "--duration", "1.5", "-o", str(out)]) == 0
    report = build_report(tmp_path)
    section = next(s for s in report.sections if s.id == "steady")
    assert section.title == STEADY.title
    assert "fig-steady-1" in report.figure_ids
    assert any("relative error of the estimated push" in p for p in section.parts if isinstance(p, str))
    # the built-in scenarios without runs keep their sections, with a note
    assert {"alpha", "handshake", "hug"} <= {s.id for s in report.sections}


def test_a_run_that_misses_its_goal_exits_3_and_says_so(tmp_path, capsys):
    strict = dataclasses.replace(STEADY, name="strict", options=STEADY.options,
                                 goal=lambda spec, m: Goal("deflection [deg]", m["deflection_deg"], -1.0, "<=",
                                                           "cannot be met: the push bends the joint"))
    register(strict)
    try:
        out = tmp_path / "strict.mcap"
        rc = main(["scenario", "strict", "--model", "truth", "--duration", "1", "-o", str(out), "--json"])
        captured = capsys.readouterr()
        assert rc == 3 and json.loads(captured.out)["goal"]["met"] is False
        assert "scenario strict missed its goal: deflection [deg]" in captured.err
        assert out.is_file()  # the evidence is kept
    finally:
        unregister("strict")


def test_registration_is_checked():
    with pytest.raises(InputError, match="already registered"):
        register(get_scenario("alpha"))
    clash = dataclasses.replace(STEADY, name="clash", options=(ScenarioOption("target_width", "float", 0.4, "x"),))
    with pytest.raises(InputError, match="--target-width differs"):
        register(clash)
    with pytest.raises(InputError, match="unknown scenario 'beta'"):
        get_scenario("beta")
    assert "clash" not in scenario_names()
