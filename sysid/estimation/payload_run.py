"""What ``sysid fit ROBOT log.mcap --payload LINK --params arm.json`` runs.

The arm's params.json (a previous ``sysid fit``) gives φ_arm, its friction terms and the
covariance of its base parameters; the logs are accumulated with the same preprocessing as
``sysid fit`` (:class:`~sysid.estimation.pipeline.FitSettings`); :func:`fit_payload` does the
rest. The output is the arm's params.json with a top-level ``payload`` object added (the
input file is never modified).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from sysid.errors import InputError, JointMismatchError
from sysid.estimation.payload import PayloadFit, fit_payload
from sysid.estimation.pipeline import FitSettings, expand_inputs, sha256_of
from sysid.regressor.identified import IdentifiedModel
from sysid.regressor.normal_equations import NormalEquations
from sysid.regressor.regressor import Regressor

__all__ = ["arm_regressor", "identify_payload", "log_normal_equations", "run_payload_fit"]


def arm_regressor(robot, params: IdentifiedModel) -> tuple[Regressor, np.ndarray]:
    """The regressor of the arm's params (its friction terms) and φ_arm in its order.

    Raises:
        JointMismatchError: the params were fitted on other joints.
    """
    if tuple(robot.joints) != params.joints:
        raise JointMismatchError(f"--params: fitted for joints {list(params.joints)}, the robot has "
                                 f"{list(robot.joints)}; load the robot with the same --joints")
    reg = Regressor(robot, params.friction_model())
    if reg.names != params.names:
        raise InputError("--params: parameter names differ from this robot's regressor; re-run sysid fit on it")
    return reg, np.array(params.values, dtype=float)


def log_normal_equations(regressor: Regressor, paths: Sequence[Path], settings: FitSettings,
                         progress=None) -> tuple[NormalEquations, list[dict]]:
    """Normal equations of logs, preprocessed as ``sysid fit`` does, and their input records."""
    import itertools

    from sysid.dataset import iter_dataset_chunks
    from sysid.estimation.accumulate import dataset_normal_equations, uniform_dt
    from sysid.estimation.pipeline import BLOCK_SAMPLES

    total, inputs = None, []
    for path in paths:
        blocks = (settings.source.chunks(path, BLOCK_SAMPLES) if settings.source is not None  # CSV logs too
                  else iter_dataset_chunks(path, BLOCK_SAMPLES))
        first = next(blocks, None)
        if first is None or first.n_samples < 2:
            raise InputError(f"{path}: fewer than 2 samples; record longer")
        dt = uniform_dt(first.t, str(path))
        spec = settings.preprocessing(dt)
        ne = dataset_normal_equations(regressor, itertools.chain([first], blocks), spec, dt, settings.chunk,
                                      settings.workers, progress, where=str(path))
        total = ne if total is None else total + ne
        inputs.append({"path": str(path), "sha256": sha256_of(path), "samples_used": ne.n_samples,
                       "preprocessing": spec.to_dict(dt)})
    return total, inputs


def identify_payload(robot, logs: Sequence[str | Path], link: str, params: IdentifiedModel, settings: FitSettings = FitSettings(),
                     consistency: str = "lmi", progress=None) -> tuple[PayloadFit, list[dict], list[str]]:
    """Fit the payload on ``link`` from logs, the arm fixed at ``params``.

    Returns:
        The fit, the inputs' records, and warnings (e.g. the arm's covariance missing).
    """
    files = expand_inputs(logs)
    if not files:
        raise InputError("--payload: no log given; pass the payload run's .mcap")
    reg, phi_arm = arm_regressor(robot, params)
    base = params.base
    warnings = []
    arm_cov = arm_e = None
    if base.cov is not None:
        arm_cov, arm_e = base.cov, base.E
    elif np.isfinite(base.std).all():
        arm_cov, arm_e = np.diag(base.std ** 2), base.E
        warnings.append("--params holds the arm's base std but not their covariance: correlations are ignored in "
                        "the payload's std")
    else:
        warnings.append("--params holds no base-parameter uncertainty: the arm is taken as exact and the payload's "
                        "std are optimistic")
    ne, inputs = log_normal_equations(reg, files, settings, progress)
    return fit_payload(reg, ne, phi_arm, link, consistency, arm_cov, arm_e), inputs, warnings


def run_payload_fit(robot, logs: Sequence[str | Path], link: str, params_path: str | Path, output: str | Path,
                    settings: FitSettings = FitSettings(), consistency: str = "lmi") -> dict:
    """Fit a payload and write the arm's params with a ``payload`` object to ``output`` (atomically).

    Returns:
        The ``--json`` summary (with its text form under ``"text"``).

    Raises:
        InputError: output is the input params file, or any input problem.
    """
    params_path, output = Path(params_path), Path(output)
    params = IdentifiedModel.load(params_path)
    if output.exists() and os.path.samefile(output, params_path):
        raise InputError(f"-o {output}: is the --params input; inputs are never overwritten, choose another name")
    from sysid.estimation.accumulate import stderr_progress

    fit, inputs, warnings = identify_payload(robot, logs, link, params, settings, consistency,
                                             progress=stderr_progress("accumulating the payload log"))
    payload = {**fit.to_dict(tuple(robot.joints)), "arm_params": str(params_path),
               "arm_params_sha256": sha256_of(params_path), "inputs": inputs, "warnings": warnings}
    params.with_payload(payload).save(output)
    p = fit.payload
    lines = [f"payload on {link}: mass {p.mass:.4f} ± {fit.std['mass']:.2g} kg, COM "
             + ", ".join(f"{c:.4f} ± {s:.2g}" for c, s in zip(p.com, fit.std["com"])) + " m",
             f"  {fit.rank}/10 directions identified, condition number {fit.condition_number:.1f}, "
             f"physically consistent: {'yes' if fit.consistent else 'no'}",
             f"  RMSE arm alone {np.sqrt(np.mean(fit.rmse_arm ** 2)):.4f} N·m, with the payload "
             f"{np.sqrt(np.mean(fit.rmse_fit ** 2)):.4f} N·m"]
    lines += [f"  warning: {w}" for w in warnings] + [f"wrote {output}"]
    return {"output": str(output), "payload": payload, "text": "\n".join(lines)}
