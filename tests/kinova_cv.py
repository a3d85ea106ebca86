"""Kinova Gen3: does cross-validation on the training files rank cut-offs and priors as the
validation runs do? (``python -m tests.kinova_cv current|sensor`` prints the table; README
"Real robot: Kinova Gen3".)

For every cut-off candidate the default fit's pipeline can take on these files and a finer
prior grid than ``--prior auto`` tries, one row: the held-out relative error of the fit on all
training files (own settling trim, QP and LMI), and the leave-one-file-out cross-validated RMSE
[N·m] with the training folds on their own trim (``cv_own``) or on the candidates' common trim
(``cv_common``, what ``sysid fit`` scores), both judged on the common samples of the held-out
file. A script, not a test: it measures, it asserts nothing.
"""

from __future__ import annotations

import math
import sys
import tempfile
from pathlib import Path

import numpy as np

from tests.kinova_grid import VALIDATION_TRIM_S, _normal_equations, _relative, _sum, setup

__all__ = ["table", "PRIORS"]

PRIORS = (0.0, 1e-4, 1e-3, 3e-3, 1e-2, 3e-2, 1e-1, 3e-1, 1.0)


def table(kind: str, folder: Path) -> list[dict]:
    """Rows of {cutoff, prior, heldout_qp, heldout_lmi, cv_own, cv_common} (inf: the fit failed)."""
    from sysid.dataset import read_dataset
    from sysid.errors import SysidError
    from sysid.estimation import FitOptions, fit_normal_equations, uniform_dt
    from sysid.estimation.fit import qp_estimate
    from sysid.estimation.pipeline import FitSettings, _bounds
    from sysid.estimation.select import cutoff_candidates
    from sysid.regressor.friction import DEFAULT_TERMS, FrictionModel
    from sysid.regressor.regressor import Regressor

    robot, train, validate = setup(kind, folder)
    reg = Regressor(robot, FrictionModel.uniform(robot.joints, DEFAULT_TERMS))
    bounds, base = _bounds(reg, "none"), reg.base
    lengths = [len(read_dataset(p).t) for p in train]
    dt = uniform_dt(read_dataset(train[0]).t, str(train[0]))
    settings = FitSettings()
    cands = [c for c in cutoff_candidates(dt)  # the pipeline's rule: settling within a quarter of each file
             if all(4 * settings.preprocessing(dt, c).trim_samples(dt) <= n for n in lengths)]
    common = max(settings.preprocessing(dt, c).trim_samples(dt) * dt for c in cands)
    rows = []
    for c in cands:
        own, com = _normal_equations(reg, train, c), _normal_equations(reg, train, c, common)
        va = _normal_equations(reg, validate, c, VALIDATION_TRIM_S)
        for w in PRIORS:
            row = {"cutoff": c, "prior": w}
            for cons in ("none", "lmi"):
                try:
                    fit = fit_normal_equations(reg, _sum(own), bounds, FitOptions(prior=w, consistency=cons), base=base)
                    row["heldout_" + ("qp" if cons == "none" else cons)] = _relative(va, fit.phi)
                except SysidError:
                    row["heldout_" + ("qp" if cons == "none" else cons)] = math.inf
            for name, folds in (("cv_own", own), ("cv_common", com)):
                ssr = count = 0.0
                try:
                    for k in range(len(folds)):
                        phi = qp_estimate(reg, _sum([f for i, f in enumerate(folds) if i != k]), bounds,
                                          FitOptions(prior=w), base)
                        ssr += float(np.sum(com[k].ssr(phi, raw=True)))
                        count += com[k].n_samples * reg.n_joints
                    row[name] = math.sqrt(ssr / count)
                except SysidError:  # a fold unbounded without a prior: what sysid fit scores as failed
                    row[name] = math.inf
            rows.append(row)
    return rows


def main(kind: str) -> None:  # pragma: no cover - a script
    with tempfile.TemporaryDirectory() as tmp:
        rows = table(kind, Path(tmp))
    print(f"{kind}: cut-off, prior, held-out QP / LMI [%], CV own / common trim [N·m]")
    for r in rows:
        print(f"  {r['cutoff']:4g} Hz  {r['prior']:<7g} {100 * r['heldout_qp']:6.2f} {100 * r['heldout_lmi']:6.2f}"
              f"   {r['cv_own']:.4f} {r['cv_common']:.4f}")
    for key in ("heldout_lmi", "cv_own", "cv_common"):
        best = min(rows, key=lambda r: r[key])
        print(f"{kind}: smallest {key}: {best['cutoff']:g} Hz, prior {best['prior']:g} "
              f"(held-out LMI {100 * best['heldout_lmi']:.2f} %)")


if __name__ == "__main__":  # pragma: no cover
    main(sys.argv[1] if len(sys.argv) > 1 else "current")
