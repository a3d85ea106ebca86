"""What ``sysid fit --check-only`` runs: the identifiability check of the training data, no fit.

The training logs are read, preprocessed and accumulated as the fit would (with the same
cross-validated cut-off, prior weight and friction choice where those are ``auto``: the check
reports on the prior the fit would use), then checked by
:func:`sysid.estimation.identifiability.identifiability`. Nothing is written.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

from sysid.errors import InputError
from sysid.estimation.accumulate import stderr_progress
from sysid.estimation.identifiability import text_lines
from sysid.estimation.pipeline import FitSettings, check_identifiability

__all__ = ["check_summary", "refuse_with_check_only", "run_check"]

#: The ``sysid fit`` options a check has no use for, refused with ``--check-only``.
_FIT_ONLY = ("--validate", "--payload", "--params", "--drive-gains", "--loaded", "--known-payload", "--motors-out")


def refuse_with_check_only(given: dict[str, object]) -> None:
    """Refuse the fit-only options given with ``--check-only`` (one line, exit 2).

    Args:
        given: option name -> its value (None, False or empty: not given).

    Raises:
        InputError: one of them was given.
    """
    used = [name for name in _FIT_ONLY if given.get(name)]
    if used:
        raise InputError(f"--check-only checks the training data without fitting: {', '.join(used)} "
                         f"belong{'s' if len(used) == 1 else ''} to a fit; drop {'it' if len(used) == 1 else 'them'} "
                         "or drop --check-only")


def check_summary(extra: dict, robot_name: str) -> dict:
    """The ``--json`` object of a check (its text under ``"text"``)."""
    ident = extra["identifiability"]
    selection = extra.get("selection", {})
    pre = extra.get("preprocessing", {})
    summary = {"check_only": True, "fitted": False, "written": None, "robot": robot_name,
               "n_samples": extra.get("n_samples"), "cutoff_hz": pre.get("cutoff_hz"),
               "prior_chosen_by": "cross-validation" if selection.get("folds") else "given",
               "identifiability": ident, "warnings": list(extra.get("warnings", []))}
    lines = [f"check only (no fit, nothing written): {robot_name}, {summary['n_samples']} samples, cut-off "
             f"{pre.get('cutoff_hz')} Hz, prior weight {ident['prior_weight']:g} ({summary['prior_chosen_by']})"]
    lines.extend(text_lines(ident))
    lines.extend(f"  warning: {w}" for w in summary["warnings"][:10])
    if len(summary["warnings"]) > 10:
        lines.append(f"  ... {len(summary['warnings']) - 10} more warnings (--json lists them)")
    summary["text"] = "\n".join(lines)
    return summary


def run_check(robot, train: Sequence[str | Path], settings: FitSettings, progress: bool = True) -> dict:
    """Read and accumulate the training data as the fit would, check, summarise; writes nothing."""
    report = None
    if progress:
        def report(label: str, done: int, total: int) -> None:
            stderr_progress(f"accumulating {label}")(done, total)
    extra = check_identifiability(robot, train, settings, report)
    if progress and sys.stderr.isatty():
        sys.stderr.write("\n")
    return check_summary(extra, robot.name)
