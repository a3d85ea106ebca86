"""What ``sysid fit`` runs: :func:`~sysid.estimation.identify`, params.json (an
:class:`~sysid.regressor.identified.IdentifiedModel` saved), and a summary for people and machines."""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from pathlib import Path

from sysid.errors import InputError
from sysid.estimation.accumulate import stderr_progress
from sysid.estimation.pipeline import FitSettings, identify
from sysid.regressor.friction import resolve_terms

__all__ = ["parse_friction_option", "parse_number_or", "run_fit", "run_fit_job", "motors_file_of", "fit_summary"]


def _terms(text: str, where: str) -> tuple[str, ...]:
    return resolve_terms(text.split(","), f"--friction {where!r}")


def parse_number_or(option: str, text: str, word: str) -> float | str:
    """``word`` itself or a number (``--prior auto``, ``--cutoff 12``).

    Raises:
        InputError: neither.
    """
    if text.strip() == word:
        return word
    try:
        return float(text)
    except ValueError:
        raise InputError(f"{option} {text!r}: expected {word} or a number") from None


def parse_friction_option(text: str, joints: Sequence[str]) -> tuple[str, ...] | dict[str, tuple[str, ...]]:
    """``"viscous,coulomb"`` (every joint), ``"j1=viscous;j2=viscous,coulomb,armature"`` (per joint,
    the others keep viscous + Coulomb) or ``"auto"`` / ``"auto,armature"`` (each joint's set chosen by
    cross-validation, :mod:`sysid.estimation.friction_select`: ``("auto", *extra terms)``)."""
    words = [w.strip() for w in text.replace(";", ",").replace("=", ",").split(",")]
    if "auto" in words:
        if "=" in text:
            raise InputError(f"--friction {text!r}: auto chooses every joint's set; give auto[,armature] alone")
        return ("auto",) + _terms(",".join(w for w in words if w != "auto"), text)
    if "=" not in text:
        return _terms(text, text)
    out: dict[str, tuple[str, ...]] = {}
    for item in text.split(";"):
        joint, _, terms = item.partition("=")
        if joint.strip() not in joints:
            raise InputError(f"--friction: {joint.strip()!r} is not an identified joint; joints are {list(joints)}")
        out[joint.strip()] = _terms(terms, item)
    return out


def fit_summary(result, extra: dict, output: Path) -> dict:
    """The ``--json`` summary of a fit (and its text form under ``"text"``)."""
    joints = result.regressor.robot.joints
    summary = {
        "output": str(output),
        "robot": result.regressor.robot.name,
        "joints": list(joints),
        "n_standard": result.regressor.n_params,
        "n_base": result.base.rank,
        "n_samples": result.train.n_samples,
        "condition_number": result.condition_number,
        "rmse_total": result.train.rmse_total,
        "rmse_per_joint": dict(zip(joints, map(float, result.train.rmse_per_joint))),
        "validation": [dict(m.to_dict(joints), dataset=name) for name, m in result.validation],
        "solver": result.qp.solver,
        "solver_status": result.qp.status,
        "kkt_residual": result.qp.kkt_residual,
        "physically_consistent": result.physically_consistent,
        "consistency_cost": result.consistency_cost,
        "warnings": list(result.warnings),
        "delay": extra.get("delay"),
        "method": extra.get("method", {"name": "ols"}),
    }
    lines = [f"fit {summary['robot']}: {len(joints)} joints, {summary['n_base']} base parameters, "
             f"{summary['n_samples']} samples, condition number {summary['condition_number']:.1f}",
             f"  solver {summary['solver']}: {summary['solver_status']} (KKT residual {summary['kkt_residual']:.1e})",
             f"  train RMSE {summary['rmse_total']:.4f} N·m: " +
             ", ".join(f"{j} {v:.4f}" for j, v in summary["rmse_per_joint"].items())]
    delay = summary["delay"] or {}
    if delay.get("how") in ("auto", "given"):  # the torque channel's delay behind the kinematics
        scores = (f" (cross-validated RMSE {delay['score_with_rmse_Nm']:.4g} N·m with, "
                  f"{delay['score_without_rmse_Nm']:.4g} without)" if delay.get("score_without_rmse_Nm") else "")
        lines.append(f"  delay of the torque behind the kinematics: {1e3 * delay['delay_s']:.3g} ms, "
                     f"{delay['how']}{scores}")
    for v in summary["validation"]:
        lines.append(f"  validation {Path(v['dataset']).name}: RMSE {v['rmse_total']:.4f} N·m "
                     f"({100 * v['relative_error']:.1f} % relative)")
    lines.append(f"  physically consistent: {'yes' if summary['physically_consistent'] else 'no'}")
    method = summary["method"]
    if method.get("name", "ols") != "ols":
        lines.append(f"  method {method['name']}: {'converged' if method['converged'] else 'NOT CONVERGED'} after "
                     f"{method['iterations']} iteration(s) ({method['reason']})")
    lines.extend(f"  warning: {w}" for w in summary["warnings"][:10])
    if len(summary["warnings"]) > 10:
        lines.append(f"  ... {len(summary['warnings']) - 10} more warnings in {output}")
    lines.append(f"wrote {output}")
    summary["text"] = "\n".join(lines)
    return summary


class _PassLines:
    """Accumulation progress off a terminal: one ``sysid fit: accumulate NAME: 1.2 s (40 windows)`` line
    per pass over a file, written when the pass ends (its time runs from its first window to its last)."""

    def __init__(self) -> None:
        self.label: str | None = None
        self.done = 0
        self.began = self.last = 0.0

    def __call__(self, label: str, done: int, total: int) -> None:
        now = time.perf_counter()
        if label != self.label or done < self.done:  # another file, or the same file's next pass
            self.close()
            self.label, self.began = label, now
        self.done, self.last = done, now

    def close(self) -> None:
        """Write the open pass's line (once)."""
        if self.label is not None:
            sys.stderr.write(f"sysid fit: accumulate {self.label}: {self.last - self.began:.1f} s "
                             f"({self.done} window{'' if self.done == 1 else 's'})\n")
            sys.stderr.flush()
        self.label, self.done = None, 0


def run_fit(robot, train: Sequence[str | Path], validate: Sequence[str | Path], settings: FitSettings,
            output: str | Path, progress: bool = True, method=None) -> dict:
    """Fit, write params.json atomically (nothing is written when anything fails), summarise.

    ``method``: a :class:`sysid.pipeline.method_options.MethodOptions` (None: least squares alone); IDIM-IV
    and DIDIM refine the least-squares fit (:func:`sysid.pipeline.refine.refine_fit`)."""
    from sysid.estimation.identified import identified_model

    drawn = False
    report = _PassLines() if progress and not sys.stderr.isatty() else None
    if progress and report is None:
        def report(label: str, done: int, total: int) -> None:
            nonlocal drawn
            stderr_progress(f"accumulating {label}")(done, total)
            drawn = True
    try:
        result, extra = identify(robot, train, validate, settings, report)
    finally:
        if isinstance(report, _PassLines):
            report.close()
        elif drawn:  # end the redrawn terminal line
            sys.stderr.write("\n")
    # --- estimation method hook: IDIM-IV / DIDIM refine the least-squares fit (sysid.pipeline.refine)
    if method is not None and method.method != "ols":
        from sysid.estimation.pipeline import expand_inputs
        from sysid.pipeline.refine import refine_fit

        result, extra = refine_fit(result, extra, expand_inputs(train), expand_inputs(validate) if validate else [],
                                   settings, method, progress)
    # (least squares writes no fit.method block: a default params.json stays as it was; a missing
    # block means ols, as the summary says)
    # --- end of the method hook
    for line in result.warnings:  # in params.json and the summary, and said where a script sees it
        if line.startswith(("implausible:", "data: limits:")):
            sys.stderr.write(f"sysid: warning: {line}\n")
    output = Path(output)
    identified_model(result, extra).save(output)
    summary = fit_summary(result, extra, output)
    return summary


def _warn_missing_motors(robot) -> None:
    """One warning line when identified joints have no motor (what the fit then assumes)."""
    import warnings

    from sysid.regressor.identified_drives import no_motors_message

    missing = [j for j, m in zip(robot.joints, robot.motors) if m is None]
    if missing:
        warnings.warn(no_motors_message(missing, f"fit of {robot.name}"), stacklevel=3)


def motors_file_of(robot: str, motors: str | Path | None) -> Path | None:
    """The motors YAML behind a robot argument: the one given, else a registered robot's own
    (:meth:`sysid.model.bundled.BundledRobot.motors_path`; None for one registered at run time
    without a file, whose motors its ``build`` already holds)."""
    from sysid.model.registry import robot_entry

    if motors is not None:
        return Path(motors)
    entry = robot_entry(robot)
    return entry.motors_path() if entry is not None else None


def run_fit_job(robot, train: Sequence[str | Path], validate: Sequence[str | Path], settings: FitSettings,
                output: str | Path, *, motors_file: Path | None = None, payload: str | None = None,
                arm_params: str | Path | None = None, drive_gains: str | None = None,
                loaded: Sequence[str | Path] = (), known_payload: str | None = None,
                motors_out: str | Path | None = None, progress: bool = True, motors_given: bool = True,
                method=None) -> dict:
    """What ``sysid fit`` runs, one of three jobs, and its summary (human text under ``"text"``):

    * the arm (:func:`run_fit`);
    * a payload on a known arm (``payload`` LINK with ``arm_params``, :mod:`sysid.estimation.payload_run`);
    * drive gains, then the arm on the rescaled torque (``drive_gains`` ``global`` with ``loaded``
      runs and their ``known_payload``, or ``sensor`` on logs with a joint-torque channel;
      ``motors_file`` is the file whose K the logs were converted with, :mod:`sysid.estimation.drive_gains_run`).

    A payload fit takes the arm's drives from its params.json unless ``motors_given`` (then they
    are checked against it). A robot without motors on identified joints gets one warning
    saying what is assumed.

    Raises:
        InputError: options of two jobs mixed, or one job's options incomplete.
        MotorSpecError: a payload fit's ``--motors`` disagrees with the arm's params.json.
    """
    if motors_out is not None and drive_gains is None:
        raise InputError(f"--motors-out {motors_out}: only --drive-gains identifies torque constants to write; add "
                         "--drive-gains global|sensor, or drop --motors-out")
    if method is not None and method.method != "ols" and (payload or arm_params or drive_gains):
        raise InputError(f"--method {method.method} refines the arm's fit; a payload or drive-gain fit is least squares "
                         "only: drop --method")
    if payload is not None or arm_params is not None:
        from sysid.estimation.payload_run import run_payload_fit
        from sysid.regressor.identified import IdentifiedModel

        if payload is None or arm_params is None:
            raise InputError("--payload LINK and --params arm.json go together: the payload is fitted on a known arm")
        robot = IdentifiedModel.load(arm_params).robot_with_drives(robot, motors_given, str(arm_params))
        _warn_missing_motors(robot)
        return run_payload_fit(robot, train, payload, arm_params, output, settings)
    _warn_missing_motors(robot)
    if drive_gains is not None:
        from sysid.estimation.drive_gains_run import run_drive_gain_fit, run_sensor_gain_fit
        from sysid.model.payload import parse_payload

        if drive_gains == "sensor":
            if loaded or known_payload:
                raise InputError("--drive-gains sensor: --loaded and --known-payload belong to --drive-gains global")
            return run_sensor_gain_fit(robot, train, output, settings, motors_file, motors_out)
        if drive_gains != "global":
            raise InputError(f"--drive-gains {drive_gains!r}: expected 'global' (runs without and with a known "
                             "payload) or 'sensor' (logs with a joint-torque channel)")
        if known_payload is None:
            raise InputError("--drive-gains global: give the load of the --loaded runs as --known-payload MASS@LINK")
        return run_drive_gain_fit(robot, train, list(loaded), parse_payload(known_payload), output, settings,
                                  motors_file, motors_out)
    return run_fit(robot, train, validate, settings, output, progress=progress, method=method)
