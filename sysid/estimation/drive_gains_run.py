"""What ``sysid fit ROBOT run.mcap --drive-gains global --loaded loaded.mcap --known-payload M@LINK`` runs.

1. The runs' normal equations with the armature identified (no known torque is subtracted,
   see :func:`sysid.estimation.drive_gains.global_gains`), the known load's ten parameters on
   its link, and the global identification of the gains g = K_true / K.
2. K first, then the arm: each joint's logged torque is rescaled by its identified g (the sums
   ``Σ Yᵀτ`` by g, ``Σ τ²`` by g²) and the arm is fitted on the runs without the load with the
   user's fit settings (:func:`sysid.estimation.fit.fit_normal_equations`).
3. params.json of that fit, with each joint's identified gain and std under
   ``motors[joint].identified``; optionally a motors YAML with the identified K
   (:func:`sysid.estimation.drive_gains.motors_yaml_text`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np

from sysid.errors import InputError
from sysid.estimation.bounds import apply_bounds_file, default_bounds, parse_fraction
from sysid.estimation.drive_gains import DriveGains, global_gains, motors_yaml_text
from sysid.estimation.payload_run import log_normal_equations
from sysid.estimation.pipeline import FitSettings, expand_inputs
from sysid.model.payload import Payload
from sysid.regressor.friction import FrictionModel
from sysid.regressor.normal_equations import NormalEquations
from sysid.regressor.regressor import Regressor

__all__ = ["identify_drive_gains", "rescale", "run_drive_gain_fit"]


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
    """Identify the gains, then the arm with them; write params.json (and a motors YAML).

    Returns:
        The ``--json`` summary (its text form under ``"text"``).
    """
    from sysid.atomic import atomic_write_text
    from sysid.estimation.fit import fit_normal_equations
    from sysid.export.params import params_dict, write_params

    gains, inputs = identify_drive_gains(robot, unloaded, loaded, known, settings)
    g = np.array([1.0 if j.torque_per_amp is None else j.torque_per_amp / j.nominal for j in gains.joints])
    friction = settings.friction
    reg = Regressor(robot, FrictionModel.per_joint(robot.joints, friction) if isinstance(friction, dict)
                    else FrictionModel.uniform(robot.joints, friction))
    ne, _ = log_normal_equations(reg, expand_inputs(unloaded), settings)
    ne = rescale(ne, g)
    if settings.bounds.strip().endswith("%") or settings.bounds.replace(".", "", 1).isdigit():
        bounds = default_bounds(reg.names, reg.nominal(), parse_fraction(settings.bounds))
    else:
        bounds = apply_bounds_file(default_bounds(reg.names, reg.nominal(), 0.3), settings.bounds)
    result = fit_normal_equations(reg, ne, bounds, settings.options, base=reg.base)
    content = params_dict(result, {"inputs": inputs, "drive_gains": gains.to_dict(),
                                   "torque_rescaled_by_identified_gains": dict(zip(robot.joints, g.tolist()))})
    for entry in gains.joints:
        if content["motors"].get(entry.joint) is not None:
            content["motors"][entry.joint]["identified"] = entry.to_dict()
    output = Path(output)
    write_params(content, output, "yaml" if output.suffix in (".yaml", ".yml") else "json")
    if motors_out is not None:
        if motors_source is None:
            raise InputError("--motors-out: the robot's motors file is unknown; give --motors FILE")
        import yaml

        atomic_write_text(motors_out, motors_yaml_text(gains, yaml.safe_load(Path(motors_source).read_text())))
    lines = [f"drive gains ({gains.method}): " + ", ".join(
        f"{j.joint} N·K {j.torque_per_amp:.4f} ± {j.std:.2g} N·m/A ({100 * (j.torque_per_amp / j.nominal - 1):+.1f} %)"
        if j.torque_per_amp is not None else f"{j.joint} refused" for j in gains.joints)]
    lines += [f"  {note}" for note in gains.notes]
    lines.append(f"  arm refitted with them: train RMSE {result.train.rmse_total:.4f} N·m")
    lines.append(f"wrote {output}" + (f" and {motors_out}" if motors_out else ""))
    return {"output": str(output), "drive_gains": gains.to_dict(), "rmse_total": result.train.rmse_total,
            "motors_out": None if motors_out is None else str(motors_out), "text": "\n".join(lines)}
