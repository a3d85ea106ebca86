"""The prior rule checked on Kinova Gen3 runs it was not designed on (``python -m tests.kinova_trapez
sensor|current`` prints the table).

The defaults' rule for one-way training data (``--prior-metric auto``,
:mod:`sysid.estimation.entropic_choice`) was compared with other rules on the two validation runs of
tests/kinova_grid.py. The seven ``joint_K_trapez`` runs of ``shared/real/kinova_gen3`` (one joint at
a time at a trapezoidal velocity, the others still: mostly gravity and friction) took no part in
that. Here the fits of the training files with the Euclidean prior and with the defaults are
scored on them: each run's relative torque error ‖τ̂ − τ‖/‖τ‖ over the identified joints, with the
fit's cut-off and delay. On the torque-sensor logs only the runs of joints 2, 4 and 6 carry a load
on their sensor channels (the others read 0.001–0.02 N·m RMS, so their relative errors say nothing).

Measured 2026-12-22: sensors, runs 2 / 4 / 6: Euclidean 24.9 / 20.8 / 55.8 %, defaults 14.4 / 9.4 /
35.3 %; current, the mean of the seven runs: Euclidean 60.8 %, defaults 57.9 % (better on runs 1, 3,
5 and 7, worse on 2, 4 and 6).
"""

from __future__ import annotations

import math
import sys
import tempfile
from pathlib import Path

import numpy as np

from tests.kinova import write_datasets
from tests.kinova_grid import VALIDATION_TRIM_S, _normal_equations, _relative, setup

__all__ = ["TRAPEZ", "compare"]

TRAPEZ = tuple(f"joint_{k}_trapez" for k in range(1, 8))


def compare(kind: str, folder: Path) -> list[dict]:
    """Per metric (euclidean, auto): the choice, the validation runs' error and each trapez run's."""
    from sysid.estimation import FitSettings, identify

    robot, train, validate = setup(kind, folder)
    trapez = write_datasets(folder, TRAPEZ, kind)
    rows = []
    for metric in ("euclidean", "auto"):
        result, extra = identify(robot, train, [], FitSettings(prior_metric=metric))
        pre = extra["preprocessing"]
        delay = pre.get("delay_s", 0.0)
        va = _normal_equations(result.regressor, validate, pre["cutoff_hz"], VALIDATION_TRIM_S, delay)
        runs = _normal_equations(result.regressor, trapez, pre["cutoff_hz"], VALIDATION_TRIM_S, delay)
        rows.append({"metric": metric, "cutoff_hz": pre["cutoff_hz"], "prior": extra["selection"].get("prior"),
                     "delay_s": delay, "validation": _relative(va, result.phi),
                     "trapez": [math.sqrt(float(np.sum(ne.ssr(result.phi, raw=True)) / np.sum(ne.ttt_raw)))
                                for ne in runs]})
    return rows


if __name__ == "__main__":
    kind = sys.argv[1] if len(sys.argv) > 1 else "sensor"
    with tempfile.TemporaryDirectory() as tmp:
        for row in compare(kind, Path(tmp)):
            print(f"{kind} {row['metric']:9s} {row['cutoff_hz']:g} Hz, prior {row['prior']:g}, delay "
                  f"{1e3 * row['delay_s']:g} ms: validation {100 * row['validation']:.2f} %; trapez runs 1-7 "
                  + " ".join(f"{100 * e:.1f}" for e in row["trapez"])
                  + f" % (mean {100 * float(np.mean(row['trapez'])):.1f} %)")
