"""What ``sysid fit ROBOT run.mcap --drive-gains global|sensor ...`` runs.

``global`` (``--loaded loaded.mcap --known-payload M@LINK``):

1. The runs' normal equations with the armature identified (no known torque is subtracted,
   see :func:`sysid.estimation.drive_gains.global_gains`), the known load's ten parameters on
   its link, and the global identification of the gains g = K_true / K.
2. K first, then the arm: each joint's logged torque is rescaled by its identified g (the sums
   ``Σ Yᵀτ`` by g, ``Σ τ²`` by g²) and the arm is fitted on the runs without the load with the
   user's fit settings (:func:`sysid.estimation.fit.fit_normal_equations`).
3. params.json of that fit, with each joint's identified gain and std under
   ``motors[joint].identified``; optionally a motors YAML with the identified K
   (:func:`sysid.estimation.drive_gains.motors_yaml_text`).

``sensor`` (logs with a joint-torque channel, ``tau_sensor``: ``sysid import --joint-torque``):
per joint N·K from the current against the sensor
(:func:`sysid.estimation.sensor_gains.gains_from_sensor`, the robot's nominal inverse dynamics
as the instrument), then steps 2 and 3 on the same logs. Joints the sensor method refuses (a
dead channel) keep the motors file's K; when every joint is refused nothing is written.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np

from sysid.errors import InputError, JointMismatchError
from sysid.estimation.drive_gains import DriveGains, global_gains, motors_yaml_text
from sysid.estimation.sensor_gains import gains_from_sensor
from sysid.estimation.payload_run import log_normal_equations
from sysid.estimation.pipeline import FitSettings, expand_inputs
from sysid.estimation.pipeline import _bounds as fit_bounds
from sysid.model.payload import Payload
from sysid.regressor.friction import FrictionModel
from sysid.regressor.normal_equations import NormalEquations
from sysid.regressor.regressor import Regressor

__all__ = ["identify_drive_gains", "identify_sensor_gains", "rescale", "run_drive_gain_fit", "run_sensor_gain_fit"]


def rescale(ne: NormalEquations, gain: np.ndarray) -> NormalEquations:
    """Normal equations of the same runs with joint j's torque multiplied by gain[j] (n,)."""
    g = np.asarray(gain, dtype=float)
    return replace(ne, ytt=ne.ytt * g[:, None], ttt=ne.ttt * g**2, ytt_raw=ne.ytt_raw * g[:, None],
                   ttt_raw=ne.ttt_raw * g**2, sum_raw=ne.sum_raw * g)


def identify_drive_gains(robot, unloaded: Sequence[str | Path], loaded: Sequence[str | Path], known: Payload,
                         settings: FitSettings = FitSettings()) -> tuple[DriveGains, list[dict]]:
    """Global identification of the drive gains (see module docstring, step 1)."""
    from sysid.estimation.accumulate import stderr_progress

    progress = stderr_progress("accumulating for the drive gains")
    loaded_files = expand_inputs(loaded)
    if not loaded_files:
        raise InputError("--drive-gains global: give the run with the known payload as --loaded RUN.mcap")
    unloaded_files = expand_inputs(unloaded)
    reg = Regressor(robot, FrictionModel.uniform(robot.joints, ("fv", "fc", "Ia")))
    links = robot.link_names
    if known.link not in links:
        raise InputError(f"--known-payload {known.mass:g}@{known.link}: not a link of an identified joint; "
                         f"choose one of {list(links)}")
    load_phi = np.zeros(reg.n_params)
    k = links.index(known.link)
    load_phi[10 * k:10 * k + 10] = known.phi()
    nes_u, inputs = [], []
    for path in unloaded_files:
        ne, info = log_normal_equations(reg, [path], settings, progress)
        nes_u.append(ne)
        inputs += [dict(i, payload=None) for i in info]
    nes_l = []
    for path in loaded_files:
        ne, info = log_normal_equations(reg, [path], settings, progress)
        nes_l.append(ne)
        inputs += [dict(i, payload=known.to_dict()) for i in info]
    gears = np.array([m.gear_ratio if m is not None else np.nan for m in robot.motors])
    return global_gains(nes_u, nes_l, load_phi, robot.torque_per_amp(), gears), inputs


def run_drive_gain_fit(robot, unloaded: Sequence[str | Path], loaded: Sequence[str | Path], known: Payload,
                       output: str | Path, settings: FitSettings = FitSettings(),
                       motors_source: str | Path | None = None, motors_out: str | Path | None = None) -> dict:
    """Identify the gains globally, then the arm with them; write params.json (and a motors YAML).

    Returns:
        The ``--json`` summary (its text form under ``"text"``).
    """
    gains, inputs = identify_drive_gains(robot, unloaded, loaded, known, settings)
    return _refit_and_write(robot, gains, inputs, expand_inputs(unloaded), output, settings, motors_source, motors_out)


def _model_torque(robot):
    """``(q, dq, ddq) -> (M, n)`` joint torques [N·m] of the robot's nominal model (the instrument)."""
    import pinocchio as pin

    model = robot.model
    data = model.createData()

    def torque(q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        return np.stack([pin.rnea(model, data, a, b, c) for a, b, c in zip(q, dq, ddq)]).reshape(len(q), -1)

    return torque


def identify_sensor_gains(robot, logs: Sequence[str | Path], settings: FitSettings = FitSettings(),
                          cutoff_hz: float = 10.0) -> tuple[DriveGains, list[dict]]:
    """Per-joint N·K from logs holding current and a joint-torque sensor (module docstring).

    Raises:
        InputError: no log, a log without a ``tau_sensor`` channel, logs at different rates,
            or every joint refused (the refusals in the message).
    """
    from sysid.dataset import iter_dataset_chunks
    from sysid.estimation.pipeline import BLOCK_SAMPLES

    files = expand_inputs(logs)
    if not files:
        raise InputError("--drive-gains sensor: no log given; pass logs with current and a joint-torque channel")
    runs, inputs, dts = [], [], []
    for path in files:
        blocks = list(settings.source.chunks(path, BLOCK_SAMPLES) if settings.source is not None  # type: ignore[attr-defined]
                      else iter_dataset_chunks(path, BLOCK_SAMPLES))
        if not blocks or sum(b.n_samples for b in blocks) < 50:
            raise InputError(f"{path}: fewer than 50 samples; the sensor method needs a longer log")
        if blocks[0].tau_sensor is None:
            raise InputError(f"{path}: no joint-torque sensor channel (topic /joint_torque_sensor); import the log "
                             "with --joint-torque TEMPLATE (e.g. 'Torque{joint}'), or use --drive-gains global")
        missing = [j for j in robot.joints if j not in blocks[0].names]
        if missing:
            raise JointMismatchError(f"{path}: the log lacks joint(s) {missing}; choose joints with --joints")
        cols = [blocks[0].names.index(j) for j in robot.joints]
        run = {k: np.concatenate([getattr(b, k) for b in blocks])[:, cols] for k in ("q", "dq", "current", "tau_sensor")}
        t = np.concatenate([b.t for b in blocks])
        dts.append(float(np.median(np.diff(t))))
        runs.append(run)
        inputs.append({"path": str(path), "samples": int(len(t)), "sample_time_s": dts[-1],
                       **(settings.source.describe(path) if settings.source is not None else {})})  # type: ignore[attr-defined]
    if max(dts) > 1.01 * min(dts):
        raise InputError(f"--drive-gains sensor: the logs have sample times {sorted(set(dts))} s; give logs at one "
                         "rate (or --rate HZ for CSV logs)")
    cat = {k: np.concatenate([r[k] for r in runs]) for k in runs[0]}
    gears = np.array([m.gear_ratio if m is not None else np.nan for m in robot.motors])
    gains = gains_from_sensor(cat["current"], cat["tau_sensor"], cat["dq"], float(np.median(dts)), robot.joints,
                              nominal=robot.torque_per_amp(), gear_ratio=gears, cutoff_hz=cutoff_hz,
                              segments=[len(r["q"]) for r in runs], q=cat["q"], model_torque=_model_torque(robot),
                              run_names=[p.name for p in files])
    if all(g.refused for g in gains.joints):
        raise InputError("--drive-gains sensor: no joint fitted: " + "; ".join(g.refused for g in gains.joints))
    return gains, inputs


def run_sensor_gain_fit(robot, logs: Sequence[str | Path], output: str | Path, settings: FitSettings = FitSettings(),
                        motors_source: str | Path | None = None, motors_out: str | Path | None = None) -> dict:
    """Identify the gains from the torque sensors, then the arm with them; write params.json.

    Returns:
        The ``--json`` summary (its text form under ``"text"``).
    """
    gains, inputs = identify_sensor_gains(robot, logs, settings)
    return _refit_and_write(robot, gains, inputs, expand_inputs(logs), output, settings, motors_source, motors_out)


def _refit_and_write(robot, gains: DriveGains, inputs: list[dict], arm_logs: Sequence[Path], output: str | Path,
                     settings: FitSettings, motors_source: str | Path | None, motors_out: str | Path | None) -> dict:
    """Steps 2 and 3 of the module docstring; the ``--json`` summary."""
    from sysid.atomic import atomic_write_text
    from sysid.estimation.fit import fit_normal_equations
    from sysid.estimation.identified import identified_model

    if motors_out is not None and motors_source is None:
        raise InputError("--motors-out: the robot's motors file is unknown; give --motors FILE")
    g = np.array([1.0 if j.torque_per_amp is None else j.torque_per_amp / j.nominal for j in gains.joints])
    friction = settings.friction
    reg = Regressor(robot, FrictionModel.per_joint(robot.joints, friction) if isinstance(friction, dict)
                    else FrictionModel.uniform(robot.joints, friction))
    ne, _ = log_normal_equations(reg, arm_logs, settings)
    ne = rescale(ne, g)
    bounds = fit_bounds(reg, settings.bounds)  # what `sysid fit` uses for --bounds (none, 30%, a file)
    result = fit_normal_equations(reg, ne, bounds, settings.options, base=reg.base)
    model = identified_model(result, {"inputs": inputs, "drive_gains": gains.to_dict(),
                                      "torque_rescaled_by_identified_gains": dict(zip(robot.joints, g.tolist()))})
    model = model.with_motor_entries("identified", {entry.joint: entry.to_dict() for entry in gains.joints})
    output = Path(output)
    model.save(output)
    if motors_out is not None:
        from sysid.yaml12 import safe_load as safe_load_yaml

        atomic_write_text(motors_out, motors_yaml_text(gains, safe_load_yaml(Path(motors_source).read_text())))
    lines = [f"drive gains ({gains.method}): " + ", ".join(
        f"{j.joint} N·K {j.torque_per_amp:.4f} ± {j.std:.2g} N·m/A ({100 * (j.torque_per_amp / j.nominal - 1):+.1f} %)"
        if j.torque_per_amp is not None else f"{j.joint} refused" for j in gains.joints)]
    lines += [f"  {note}" for note in gains.notes]
    lines.append(f"  arm refitted with them: train RMSE {result.train.rmse_total:.4f} N·m")
    lines.append(f"wrote {output}" + (f" and {motors_out}" if motors_out else ""))
    return {"output": str(output), "drive_gains": gains.to_dict(), "rmse_total": result.train.rmse_total,
            "motors_out": None if motors_out is None else str(motors_out), "text": "\n".join(lines)}
