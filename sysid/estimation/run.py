"""What ``sysid fit`` runs: :func:`identify`, params.json, and a summary for people and machines."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from sysid.errors import InputError
from sysid.estimation.accumulate import stderr_progress
from sysid.estimation.pipeline import FitSettings, identify
from sysid.regressor.friction import TERMS

__all__ = ["parse_friction_option", "parse_number_or", "run_fit", "fit_summary"]

_LONG = {"viscous": "fv", "coulomb": "fc", "offset": "fo", "armature": "Ia"}


def _terms(text: str, where: str) -> tuple[str, ...]:
    terms = tuple(_LONG.get(t.strip(), t.strip()) for t in text.split(",") if t.strip())
    unknown = [t for t in terms if t not in TERMS]
    if unknown:
        raise InputError(f"--friction {where!r}: unknown term(s) {unknown}; use viscous, coulomb, offset, armature")
    return terms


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
    """``"viscous,coulomb"`` (every joint) or ``"j1=viscous;j2=viscous,coulomb,armature"`` (per joint,
    the others keep viscous + Coulomb)."""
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
    }
    lines = [f"fit {summary['robot']}: {len(joints)} joints, {summary['n_base']} base parameters, "
             f"{summary['n_samples']} samples, condition number {summary['condition_number']:.1f}",
             f"  solver {summary['solver']}: {summary['solver_status']} (KKT residual {summary['kkt_residual']:.1e})",
             f"  train RMSE {summary['rmse_total']:.4f} N·m: " +
             ", ".join(f"{j} {v:.4f}" for j, v in summary["rmse_per_joint"].items())]
    for v in summary["validation"]:
        lines.append(f"  validation {Path(v['dataset']).name}: RMSE {v['rmse_total']:.4f} N·m "
                     f"({100 * v['relative_error']:.1f} % relative)")
    lines.append(f"  physically consistent: {'yes' if summary['physically_consistent'] else 'no'}")
    lines.extend(f"  warning: {w}" for w in summary["warnings"][:10])
    if len(summary["warnings"]) > 10:
        lines.append(f"  ... {len(summary['warnings']) - 10} more warnings in {output}")
    lines.append(f"wrote {output}")
    summary["text"] = "\n".join(lines)
    return summary


def run_fit(robot, train: Sequence[str | Path], validate: Sequence[str | Path], settings: FitSettings,
            output: str | Path, progress: bool = True) -> dict:
    """Fit, write params.json atomically (nothing is written when anything fails), summarise."""
    from sysid.export.params import params_dict, write_params

    report = None
    if progress:
        def report(label: str, done: int, total: int) -> None:
            stderr_progress(f"accumulating {label}")(done, total)
    result, extra = identify(robot, train, validate, settings, report)
    output = Path(output)
    write_params(params_dict(result, extra), output, "yaml" if output.suffix in (".yaml", ".yml") else "json")
    summary = fit_summary(result, extra, output)
    return summary
