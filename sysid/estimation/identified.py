"""A fit's :class:`~sysid.regressor.identified.IdentifiedModel`: built once, from the :class:`FitResult`.

Everything downstream (params.json, export, replay, scenarios, gravity compensation, the
report) reads the identified model from this record, so the fit's numbers are converted in one
place only.
"""

from __future__ import annotations

import math
from datetime import datetime, timezone
from typing import Any

import numpy as np

from sysid.regressor.identified import BaseBlock, IdentifiedModel, StandardParameters
from sysid.regressor.identified_drives import drives_block
from sysid.regressor.identified_io import finite_or_none

__all__ = ["identified_model"]


def _fit_block(result) -> dict[str, Any]:
    """The ``fit`` metadata of params.json: the figures a reviewer checks."""
    robot = result.regressor.robot
    return {
        "condition_number": result.condition_number,
        "train": result.train.to_dict(robot.joints),
        "validation": [dict(m.to_dict(robot.joints), dataset=name) for name, m in result.validation],
        "solver": {"name": result.qp.solver, "status": result.qp.status, "kkt_residual": result.qp.kkt_residual,
                   "objective": result.qp.objective},
        "bounds": result.bounds.to_dict(),
        "n_samples": result.train.n_samples,
        "physically_consistent": result.physically_consistent,
        "consistency": [{"link": c.link, "consistent": c.consistent, "min_eigenvalue": c.min_eigenvalue,
                         "max_eigenvalue": c.max_eigenvalue} for c in result.consistency],
        "consistency_mode": result.options.consistency,
        "consistency_cost": result.consistency_cost,
        "weighting": result.options.weighting,
        "weights": dict(zip(robot.joints, map(float, result.weights))),
        "sigma_per_joint": dict(zip(robot.joints, map(float, result.sigma))),
        **({} if result.noise_floor is None else
           {"noise_floor_estimate_Nm": dict(zip(robot.joints, map(float, result.noise_floor)))}),
        "regularization": result.regularization,
        "warnings": list(result.warnings),
    }


def identified_model(result, extra_fit: dict | None = None) -> IdentifiedModel:
    """The identified model of a :class:`sysid.estimation.FitResult`.

    Args:
        result: the fit.
        extra_fit: more entries for the ``fit`` block (preprocessing, inputs, validation...).
    """
    reg = result.regressor
    robot = reg.robot
    base = result.base
    std_of_standard = np.full(reg.n_params, np.nan)
    for k, i in enumerate(base.base_index):  # a base column that stands alone has its own std
        if not np.any(base.K[k]):
            std_of_standard[i] = result.beta_std[k]
    friction = {joint: {t: float(result.phi[reg.names.index(f"{joint}.{t}")]) for t in reg.friction.terms[i]}
                for i, joint in enumerate(robot.joints)}
    motors = {}
    for joint, motor, arm in zip(robot.joints, robot.motors, reg.armature_known()):
        motors[joint] = None if motor is None else {
            "gear_ratio": motor.gear_ratio, "torque_constant": motor.torque_constant,
            "rotor_inertia": motor.rotor_inertia, "current_limit": finite_or_none(motor.current_limit),
            "armature_known": float(arm)}
    fit = _fit_block(result)
    fit.update(extra_fit or {})
    return IdentifiedModel(
        robot_name=robot.name, robot_source=robot.source, robot_urdf=robot.urdf, joints=tuple(robot.joints),
        links=tuple(robot.link_names), locked_joints_deg={k: math.degrees(v) for k, v in robot.locked.items()},
        limits={j: robot.drives[j].limits.as_dict() for j in robot.movable},
        friction_terms=dict(zip(robot.joints, map(tuple, reg.friction.terms))), coulomb_eps=reg.friction.coulomb_eps,
        stribeck_velocity=reg.friction.to_dict().get("stribeck_velocity"),
        standard=StandardParameters(reg.names, result.phi, result.nominal, result.bounds.lower, result.bounds.upper,
                                    std_of_standard),
        base=BaseBlock(base.names, base.combinations(), result.beta, result.beta_std, result.beta_cov,
                       result.beta_rel_std, base.base_index, base.E),
        friction=friction, motors=motors, fit=fit, drives=drives_block(robot),
        created=datetime.now(timezone.utc).isoformat(timespec="seconds"), robot=robot)
