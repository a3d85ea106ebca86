"""`sysid replay`: the momentum observer over a recorded or imported log.

On free motion the estimate τ̂_ext is the model's residual: its RMS says how good the
identified model is for the observer (``residual_rms``). When the log carries a known
external torque (simulated runs: ``tau_ext_true``), the estimate is compared with it:
``tracking_rmse`` and ``delay_s``, the lag that best aligns the two (cross-correlation over
lags up to 0.5 s; the first-order observer alone lags by about 1/L).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from sysid.errors import InputError, JointMismatchError
from sysid.regressor.identified import IdentifiedModel
from sysid.runtime.dynamics import RigidBodyModel, identified_dynamics, nominal_dynamics
from sysid.runtime.observer import ObserverGains, replay_observer

__all__ = ["replay_dataset", "estimate_delay", "run_replay"]


def estimate_delay(estimate: np.ndarray, truth: np.ndarray, dt: float, max_lag_s: float = 0.5) -> float:
    """The lag [s] (>= 0) at which ``estimate`` best matches ``truth`` delayed, (N, n) arrays."""
    best, best_err = 0, np.inf
    for lag in range(0, max(1, int(round(max_lag_s / dt))) + 1):
        err = np.mean((estimate[lag:] - truth[: truth.shape[0] - lag]) ** 2)
        if err < best_err:
            best, best_err = lag, err
    return best * dt


def replay_dataset(dataset, dynamics: RigidBodyModel, gain: float) -> tuple[np.ndarray, dict]:
    """τ̂_ext over a dataset and its metrics.

    Args:
        dataset: a :class:`sysid.dataset.Dataset` holding the model's joints.
        dynamics: the observer's model.
        gain: observer gain L [1/s] for every joint.

    Returns:
        τ̂_ext (N, n) [N·m] in the model's joint order, and a metrics dict.
    """
    missing = [j for j in dynamics.joints if j not in dataset.names]
    if missing:
        raise JointMismatchError(f"the log lacks joints {missing} of the model; replay the robot it was recorded on")
    ds = dataset.select(list(dynamics.joints))
    estimate = replay_observer(dynamics, ObserverGains(np.full(len(ds.names), gain)), ds.t, ds.q, ds.dq, ds.tau)
    settle = min(ds.n_samples - 1, int(np.ceil(5.0 / gain / ds.dt)))  # skip 5 time constants of start-up
    metrics = {"model": dynamics.source, "observer_gain": gain, "n_samples": ds.n_samples,
               "residual_rms": float(np.sqrt(np.mean(estimate[settle:] ** 2))),
               "residual_rms_per_joint": dict(zip(ds.names, map(float, np.sqrt(np.mean(estimate[settle:] ** 2,
                                                                                     axis=0)))))}
    if ds.tau_ext_true is not None and np.any(ds.tau_ext_true != 0):
        err = estimate[settle:] - ds.tau_ext_true[settle:]
        metrics["tracking_rmse"] = float(np.sqrt(np.mean(err**2)))
        metrics["delay_s"] = estimate_delay(estimate[settle:], ds.tau_ext_true[settle:], ds.dt)
    return estimate, metrics


def run_replay(robot, log_path: str | Path, params: IdentifiedModel | str | Path | None, output: str | Path | None,
               gain: float = 50.0, nominal: bool = False, motors_given: bool = True) -> dict:
    """What ``sysid replay`` runs: read, observe, write the log with ``/estimate/tau_ext``, summarise.

    With ``params``, the robot takes the drives the fit used (rotor inertia, nominal friction,
    limits) unless ``motors_given`` (a ``--motors`` given now, checked against them instead), so
    a replay without ``--motors`` equals one with them. ``nominal`` observes with the URDF's
    inertias and those drives; otherwise with the identified model.

    Raises:
        MotorSpecError: ``--motors`` disagrees with the motors params.json was fitted with.
    """
    import warnings

    from sysid.dataset import read_dataset, write_dataset
    from sysid.regressor.identified_drives import no_motors_message

    if params is None and not nominal:
        raise InputError("the observer needs identified parameters: give --params params.json (or --model nominal)")
    loaded = None
    if params is not None:
        loaded = params if isinstance(params, IdentifiedModel) else IdentifiedModel.load(params)
        robot = loaded.robot_with_drives(robot, motors_given, str(params) if loaded is not params else "params")
    missing = [j for j, m in zip(robot.joints, robot.motors) if m is None]
    if missing:
        warnings.warn(no_motors_message(missing, f"replay on {robot.name}"), stacklevel=2)
    dynamics = nominal_dynamics(robot) if nominal else identified_dynamics(robot, loaded)
    if not nominal and not isinstance(params, IdentifiedModel):
        dynamics = replace(dynamics, source=f"params:{params}")
    dataset = read_dataset(log_path)
    estimate, metrics = replay_dataset(dataset, dynamics, gain)
    if output is not None:
        ds = dataset.select(list(dynamics.joints))
        meta = dict(ds.metadata)
        meta["replay"] = {"source": str(log_path), **{k: v for k, v in metrics.items()
                                                       if not isinstance(v, dict)}}
        write_dataset(replace(ds, tau_ext_est=estimate, metadata=meta), output)
        metrics["output"] = str(output)
    return metrics
