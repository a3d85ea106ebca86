"""Kinova Gen3 real logs: the Euclidean and the entropic prior compared (``python -m tests.kinova_priors
sensor|current`` prints the table; the logs of ``shared/real/kinova_gen3``, see tests/kinova.py).

Every number is the held-out relative torque error of tests/kinova_grid.py (the two validation
runs, which no choice sees). Per cut-off:

- each prior metric at each weight of a fixed list (consistency: LMI for the Euclidean fit, as the
  defaults; none needed for the entropic one), with its leave-one-file-out score on the training
  files (the rule ``--prior auto`` uses for the Euclidean weight), and of each of
  :data:`BLOCKS_PER_FILE` time blocks per file (``cv-blocks``: more, shorter folds);
- the entropic weight chosen by evidence (:mod:`sysid.estimation.evidence`) and by either
  cross-validation;
- the comparison of Lee et al. at equal training error: the entropic weight whose training
  least-squares cost equals that of the Euclidean fit at the cross-validated Euclidean weight
  (the training cost rises monotonically with the weight: bisection on log w), so the held-out
  difference comes from the prior's shape alone.

Measured 2026-12-21 (held-out %, Euclidean at its leave-one-file-out weight against the entropic
prior at the same training cost): torque sensors 17.17/17.18 (8 Hz), 16.80/16.59 (12 Hz),
23.19/22.69 (20 Hz), 45.03/44.89 (40 Hz); current 31.56/29.34, 28.31/27.99, 29.32/28.57,
50.71/50.54. At equal training error the entropic prior is as good or better at every cut-off
(by up to 2.2 points). The best fixed weights are the entropic prior's (12.63 % sensor at 12 Hz,
w 1; 27.07 % current at 12 Hz, w 1), but no rule on the training data finds them.
"""

from __future__ import annotations

import math
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

from tests.kinova_grid import VALIDATION_TRIM_S, _normal_equations, _relative, _sum, setup

__all__ = ["WEIGHTS", "compare"]

WEIGHTS = (1e-4, 1e-3, 1e-2, 1e-1, 1.0, 10.0, 100.0)
CUTOFFS = (8.0, 12.0, 20.0, 40.0)
#: Time blocks per training file for the leave-one-block-out rule (more folds than the files alone).
BLOCKS_PER_FILE = 3


def _fit(reg, ne, bounds, metric: str, weight: float):
    from sysid.estimation import FitOptions, fit_normal_equations

    consistency = "lmi" if metric == "euclidean" else "none"
    return fit_normal_equations(reg, ne, bounds, FitOptions(consistency=consistency, prior=weight,
                                                            prior_metric=metric), base=reg.base).phi


def _cv(reg, parts, bounds, metric, weight) -> float:
    """Leave-one-file-out relative error on the training files."""
    errs = []
    for k, held in enumerate(parts):
        rest = _sum([p for i, p in enumerate(parts) if i != k])
        errs.append(_relative([held], _fit(reg, rest, bounds, metric, weight)))
    return float(np.mean(errs))


def _blocks(reg, files, cutoff, per_file: int = BLOCKS_PER_FILE) -> list:
    """Each training file's normal equations cut into ``per_file`` contiguous time blocks (all files' blocks)."""
    from sysid.dataset import read_dataset
    from sysid.estimation import dataset_normal_equations, uniform_dt
    from sysid.estimation.pipeline import FitSettings

    out = []
    for path, whole in zip(files, _normal_equations(reg, files, cutoff)):
        ds = read_dataset(path)
        dt = uniform_dt(ds.t, str(path))
        parts: list = []
        spec = FitSettings(cutoff_hz=cutoff).preprocessing(dt)
        dataset_normal_equations(reg, ds, spec, dt, parts=parts,
                                 part_size=-(-whole.n_samples // per_file) * spec.decimate)  # in raw samples
        out.extend(parts)
    return out


def _equal_training_weight(reg, ne, bounds, target_ssr: float) -> float:
    """The entropic weight whose training cost equals ``target_ssr`` (bisection on log w)."""
    from sysid.errors import SysidError

    lo, hi = -8.0, 3.0
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        try:
            ssr = float(np.sum(ne.ssr(_fit(reg, ne, bounds, "entropic", 10.0 ** mid))))
        except SysidError:  # a weight whose fit fails: treated as too far from the target, on the side of hi
            hi = mid
            continue
        lo, hi = (mid, hi) if ssr < target_ssr else (lo, mid)
    return 10.0 ** lo


def compare(kind: str, say=print) -> list[dict]:
    """Rows of {cutoff, metric, weight, rule, cv, heldout, train_ssr} for ``kind`` = sensor or current."""
    from sysid.errors import SysidError
    from sysid.estimation import FitOptions
    from sysid.estimation.evidence import evidence_weight
    from sysid.estimation.pipeline import _bounds
    from sysid.regressor.friction import DEFAULT_TERMS, FrictionModel
    from sysid.regressor.regressor import Regressor

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        robot, train, validate = setup(kind, Path(tmp))
        reg = Regressor(robot, FrictionModel.uniform(robot.joints, DEFAULT_TERMS))
        bounds = _bounds(reg, "none")
        for cutoff in CUTOFFS:
            try:
                parts = _normal_equations(reg, train, cutoff)
            except SysidError as exc:
                say(f"{cutoff:g} Hz: {exc}")
                continue
            tr, va = _sum(parts), _normal_equations(reg, validate, cutoff, VALIDATION_TRIM_S)

            def row(metric, weight, rule, cv=math.nan):
                try:
                    phi = _fit(reg, tr, bounds, metric, weight)
                    r = {"cutoff": cutoff, "metric": metric, "weight": weight, "rule": rule, "cv": cv,
                         "heldout": _relative(va, phi), "train_ssr": float(np.sum(tr.ssr(phi)))}
                except SysidError as exc:
                    r = {"cutoff": cutoff, "metric": metric, "weight": weight, "rule": rule, "cv": cv,
                         "heldout": math.inf, "train_ssr": math.inf, "failed": str(exc)[:80]}
                rows.append(r)
                say(f"{cutoff:5g} Hz {metric:9} w {weight:10.3g} {rule:14} cv {100 * cv:6.2f} %  held-out "
                    f"{100 * r['heldout']:6.2f} %")
                return r

            cvs = {}
            for metric in ("euclidean", "entropic"):
                for w in WEIGHTS:
                    try:
                        cvs[metric, w] = _cv(reg, parts, bounds, metric, w)
                    except SysidError:
                        cvs[metric, w] = math.inf
                    row(metric, w, "fixed", cvs[metric, w])
            for metric in ("euclidean", "entropic"):
                best = min(WEIGHTS, key=lambda w: cvs[metric, w])
                row(metric, best, "cv", cvs[metric, best])
            blocks = _blocks(reg, train, cutoff)
            for metric in ("euclidean", "entropic"):
                scores = {}
                for w in WEIGHTS:
                    try:
                        scores[w] = _cv(reg, blocks, bounds, metric, w)
                    except SysidError:
                        scores[w] = math.inf
                best = min(WEIGHTS, key=lambda w: scores[w])
                row(metric, best, "cv-blocks", scores[best])
            w_ev, _ = evidence_weight(reg, tr, bounds, FitOptions(), reg.base)
            row("entropic", w_ev, "evidence")
            best_e = min(WEIGHTS, key=lambda w: cvs["euclidean", w])
            target = float(np.sum(tr.ssr(_fit(reg, tr, bounds, "euclidean", best_e))))
            row("entropic", _equal_training_weight(reg, tr, bounds, target), "equal-train")
    return rows


if __name__ == "__main__":  # pragma: no cover - a script
    compare(sys.argv[1] if len(sys.argv) > 1 else "sensor", lambda line: print(line, flush=True))
