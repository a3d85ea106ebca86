"""What every scenario run shares: the simulated robot, the observer on the chosen model, and the
10 ms interaction loop with the variable admittance on the admitted joints.

Each scenario puts the simulated robot (its TRUE parameters) under the runtime of
:mod:`sysid.runtime.loop`: the observer estimates the person's torque from current and encoder
with the model it is given (identified params.json normally), the variable admittance modifies
the trajectory, the drivers follow it. The person is a model (:mod:`sysid.runtime.human`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from sysid.errors import InputError
from sysid.scenarios.spec import PERIOD, ScenarioSpec

__all__ = ["Setup", "deg_dict", "joint_index", "run_admitted", "setup"]


class Setup:
    """The robot (with the scenario's locks), the simulated plant and the observer of one run."""

    def __init__(self, robot: Any, plant: Any, observer: Any) -> None:
        self.robot, self.plant, self.observer = robot, plant, observer


def _dynamics(spec: ScenarioSpec, robot: Any, plant: Any) -> Any:
    from sysid.runtime.dynamics import RigidBodyModel, identified_dynamics, nominal_dynamics

    if spec.model == "params":
        return identified_dynamics(robot, spec.params)
    if spec.model == "nominal":
        return nominal_dynamics(robot)
    truth = plant.truth
    law = truth.friction_law()
    others = {t: v for t, v in law.values.items() if t not in ("fv", "fc", "fo")}
    return RigidBodyModel(robot.joints, truth.model.copy(), truth.viscous, truth.coulomb, truth.offset,
                          plant.config.coulomb_eps, "truth", others, law.stribeck_velocity, law.gravity)


def setup(spec: ScenarioSpec, locked: Mapping[str, float] | None = None) -> Setup:
    """Load the spec's robot (joints locked at ``locked`` [rad]), its simulated plant and the observer.

    A scenario played by the paper's arms (one some registry entry lists arms for) needs a robot
    whose entry says which of its joints play them; with a params.json the robot takes the
    drives the fit used.

    Raises:
        InputError: the robot has no arms for the scenario (a URDF loaded from a path has none).
    """
    import warnings

    from sysid.acquisition import SimulatedRobot
    from sysid.acquisition.truth import DEFAULT_TRUTH_SEED
    from sysid.model.registry import BUNDLED, load_robot, scenario_arms
    from sysid.regressor.identified_drives import no_motors_message
    from sysid.runtime.observer import MomentumObserver, ObserverGains

    if any(spec.name in entry.scenario_arms for entry in BUNDLED.values()):
        scenario_arms(spec.robot, spec.name)  # the real limit first: a paper-arm scenario needs the robot's arms
    robot = load_robot(spec.robot)
    if spec.params is not None and spec.model in ("params", "nominal"):
        from sysid.regressor.identified import IdentifiedModel

        robot = IdentifiedModel.load(spec.params).robot_with_drives(robot, False, str(spec.params))
    robot = robot.select(locked=dict(locked)) if locked else robot
    missing = [j for j, m in zip(robot.joints, robot.motors) if m is None]
    if missing:
        warnings.warn(no_motors_message(missing, f"scenario {spec.name} on {robot.name}"), stacklevel=2)
    plant = SimulatedRobot(robot, seed=spec.seed, truth_seed=spec.truth_seed or DEFAULT_TRUTH_SEED)
    dynamics = _dynamics(spec, robot, plant)
    observer = MomentumObserver(dynamics, ObserverGains(np.full(robot.dof, spec.observer_gain)), PERIOD)
    return Setup(robot, plant, observer)


def joint_index(robot: Any, names: list[str]) -> tuple[int, ...]:
    """Columns of ``names`` in the robot's joints.

    Raises:
        InputError: a joint the robot does not identify.
    """
    missing = [n for n in names if n not in robot.joints]
    if missing:
        raise InputError(f"scenario needs joints {missing}, which {robot.name} does not identify")
    return tuple(robot.joints.index(n) for n in names)


def run_admitted(run: Setup, joints: list, admitted_names: list[str], hold_deg: Mapping[str, float],
                 person: Callable, duration: float, plan: Callable | None = None) -> tuple[tuple[int, ...], Any,
                                                                                            tuple[str, ...]]:
    """Run the loop: the admittance on ``admitted_names``, every other joint held at ``hold_deg``.

    Args:
        run: from :func:`setup`.
        joints: the :class:`sysid.runtime.admittance.AdmittanceJoint` of each admitted joint.
        admitted_names: their robot joint names.
        hold_deg: joint → held angle [deg] (0 for the others).
        person: a person model whose ``torque(t, q, dq)`` is the (n,) external torque [N·m].
        duration: run time [s]; plan: t → (θ, θ̇, θ̈) of the admitted joints, or None.

    Returns:
        (admitted columns, the :class:`sysid.runtime.loop.InteractionLog`, damping-ratio warnings).
    """
    from sysid.runtime.admittance import VariableAdmittance, damping_ratio_check
    from sysid.runtime.loop import run_interaction

    robot, plant = run.robot, run.plant
    idx = joint_index(robot, admitted_names)
    warnings = damping_ratio_check(list(joints))
    lim = robot.limit_arrays()
    admittance = VariableAdmittance(tuple(joints), PERIOD, lim["lower"][list(idx)], lim["upper"][list(idx)])
    q_hold = np.radians([hold_deg.get(n, 0.0) for n in robot.joints])
    q0 = q_hold.copy()
    q0[list(idx)] = admittance.theta_m
    plant.reset(q0)
    log = run_interaction(plant, run.observer, admittance, idx, q_hold, person.torque, duration, PERIOD, plan)
    return idx, log, tuple(warnings)


def deg_dict(names: list[str], values: np.ndarray) -> dict[str, float]:
    """joint → value as floats (values already in the unit wanted)."""
    return dict(zip(names, map(float, values)))
