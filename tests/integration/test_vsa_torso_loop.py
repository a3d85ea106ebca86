"""The whole loop on the seed-001 torso: excite, record, fit, then reach with the identified parameters.

`sysid excite` offers ``random`` and ``optimized`` for vsa_torso (``paper`` is ever6's Table 1–2
excitation only). The default test runs the random preset (~15 s); the optimized one is
``-m slow``.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pinocchio as pin
import pytest

from sysid.acquisition import draw_true_robot
from sysid.model import load_robot
from sysid.pipeline.reach_run import ReachSpec, run_reach
from sysid.runtime import GravityCompensation
from sysid_cli.app import main

from tests.helpers import run_cli

REACHES = [("right", (0.2, 0.1, -0.05)), ("left", (0.2, 0.54, -0.05))]
# "Equal" for nominal vs identified compensation. After the move the integral (T_i = 2 s) unwinds
# what it gathered from the lag of the motion (inertia and friction, not compensated); that
# leaves ~0.1 mm after the 3 s hold and moves the 1 mm crossing by a few ticks whatever the
# gravity model — the run with the true parameters (printed) lands there too. The nominal
# model's ~5 % gravity error shifts the figures by less than these amounts.
EQUAL_FINAL_M = 1e-4
EQUAL_SETTLE_S = 0.05  # ~6 control periods


def _cli(capsys, *args: str) -> dict:
    """A command in this process (``sysid reach``)."""
    rc = main([*args, "--json"])
    out, err = capsys.readouterr()
    assert rc == 0, err
    return json.loads(out)


def _sysid(*args: str) -> dict:
    """A command as the user runs it, in its own process."""
    result = run_cli(*args, "--json")
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout)


def _settle(value: float | None) -> float:
    return math.inf if value is None else value


def _loop(tmp_path, capsys, preset: str, *extra: str) -> None:
    traj, run, params = tmp_path / "traj.csv", tmp_path / "run.mcap", tmp_path / "params.json"
    _sysid("excite", "vsa_torso", "--preset", preset, "-o", str(traj), *extra)
    _sysid("record", "vsa_torso", str(traj), "-o", str(run), "--quiet")
    fit = _sysid("fit", "vsa_torso", str(run), "-o", str(params))
    assert fit["solver_status"] and fit["n_samples"] > 1000
    figures = {}
    for arm, target in REACHES:
        xyz = [f"{v:g}" for v in target]
        for label, flags in (("none", []), ("nominal", ["--nominal-gravity"]),
                             ("identified", ["--params", str(params)])):
            figures[arm, label] = _cli(capsys, "reach", "vsa_torso", "--arm", arm, "--target", *xyz, *flags)
    # the oracle: compensation with the simulation's true parameters (not available to a user)
    robot = load_robot("vsa_torso")
    truth = draw_true_robot(robot)
    oracle = GravityCompensation("identified", robot.joints, truth.model, truth.offset, "truth")
    for arm, target in REACHES:
        figures[arm, "truth"] = run_reach(robot, ReachSpec(arm=arm, target=target), oracle).summary()
    with capsys.disabled():
        print(f"\nvsa_torso loop ({preset} excitation, fit RMSE {fit['rmse_total']:.4f} N·m); same PID gains, "
              "2 s move + 3 s hold at 8 ms:")
        for (arm, label), s in figures.items():
            settle = "not settled" if s["settling_time_s"] is None else f"{s['settling_time_s']:.3f} s"
            print(f"  {arm:5s} {label:10s} final error {1e3 * s['final_error_m']:7.3f} mm   settling {settle}")

    for arm, _ in REACHES:
        none, nominal, ident = (figures[arm, k] for k in ("none", "nominal", "identified"))
        assert ident["final_error_m"] < none["final_error_m"]
        assert _settle(ident["settling_time_s"]) < _settle(none["settling_time_s"])
        # nominal compensation lands in between, or equal to the identified one
        assert ident["final_error_m"] - EQUAL_FINAL_M <= nominal["final_error_m"] <= none["final_error_m"]
        assert _settle(ident["settling_time_s"]) - EQUAL_SETTLE_S <= _settle(nominal["settling_time_s"]) \
            <= _settle(none["settling_time_s"])
        assert not ident["saturated"]

    # what the identification bought: the gravity model along the reach paths is closer to the truth
    ident_g = GravityCompensation.identified(params, robot)
    nominal_g = GravityCompensation.nominal(robot)
    for arm, target in REACHES:
        q = run_reach(robot, ReachSpec(arm=arm, target=target, hold_s=0.0)).q
        true_g = np.array([pin.computeGeneralizedGravity(truth.model, truth.model.createData(), row) for row in q])
        err = {name: float(np.sqrt(((g(q) - true_g) ** 2).mean())) for name, g in
               (("nominal", nominal_g), ("identified", ident_g))}
        with capsys.disabled():
            print(f"  {arm:5s} RMS gravity error along the path: nominal {err['nominal']:.4f}, identified "
                  f"{err['identified']:.4f} N·m")
        assert err["identified"] < err["nominal"]


def test_loop_random_excitation(tmp_path, capsys):
    _loop(tmp_path, capsys, "random")


@pytest.mark.slow
def test_loop_optimized_excitation(tmp_path, capsys):
    _loop(tmp_path, capsys, "optimized", "--time-limit", "30")
