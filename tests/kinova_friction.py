"""Kinova Gen3 real logs: ``--friction auto`` and load-dependent Coulomb against the default friction.

``python -m tests.kinova_friction`` prints, for the current-based (A, 7 joints) and the
torque-sensor-based (B, joints 1-6) fits, the held-out relative torque error averaged over the
two validation runs (the measure of :mod:`tests.kinova_grid`: same trimmed samples whatever the
cut-off), and the friction set ``--friction auto`` chose per joint with its scores; ``load`` is
``--friction viscous,coulomb,load``. ``which=default,load`` (or ``--which=``) runs only those.
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

from tests.kinova import real_dir
from tests.kinova_grid import VALIDATION_TRIM_S, _normal_equations, _relative, setup

__all__ = ["compare"]


#: The friction settings compared: label -> ``FitSettings.friction``.
SETS = {"default": ("fv", "fc"), "auto": ("auto",), "load": ("fv", "fc", "fl")}


def compare(kind: str, folder: Path, which: tuple[str, ...] = ("default", "auto")) -> dict:
    """Defaults vs ``--friction auto`` (and the others of :data:`SETS` in ``which``) on one kind
    (current or sensor): errors and the choice."""
    from sysid.estimation import FitSettings, identify

    robot, train, validate = setup(kind, folder)
    out = {}
    for label, friction in SETS.items():
        if label not in which:
            continue
        result, extra = identify(robot, train, validate, FitSettings(friction=friction))
        va = _normal_equations(result.regressor, validate, extra["preprocessing"]["cutoff_hz"], VALIDATION_TRIM_S)
        out[label] = {"heldout_relative": _relative(va, result.phi),
                      "cutoff_hz": extra["preprocessing"]["cutoff_hz"], "prior": extra["selection"].get("prior"),
                      "friction": extra["selection"].get("friction")}
        print(kind, label, json.dumps(out[label], default=str), file=sys.stderr, flush=True)
    return out


if __name__ == "__main__":
    if real_dir() is None:
        sys.exit("no Kinova logs (set SYSID_REAL_DIR)")
    args = sys.argv[1:]
    which = ("auto",) if "--auto-only" in args else ("default", "auto")
    for arg in args:
        if arg.startswith(("--which=", "which=")):
            which = tuple(arg.split("=", 1)[1].split(","))
    kinds = [a for a in args if not a.startswith("--")] or ["current", "sensor"]
    with tempfile.TemporaryDirectory() as tmp:
        table = {kind: compare(kind, Path(tmp), which) for kind in kinds}
    print(json.dumps(table, indent=1, default=str))
