"""Kinova Gen3 real-log comparison: sysid's defaults against an option grid, the CAD model and a
plain least squares (used by the slow test and the benchmark; ``python -m tests.kinova_grid``
prints the table).

Every number is the held-out relative torque error ‖τ̂ − τ‖/‖τ‖ (raw measured torque, all
identified joints), averaged over the two validation runs, which no choice ever sees. Every
candidate is scored on the same validation samples: :data:`VALIDATION_TRIM_S` dropped at both
ends of each run (more than the longest filter settling of the grid), whatever its cut-off.
"""

from __future__ import annotations

import itertools
import math
import sys
import tempfile
from pathlib import Path

import numpy as np

from tests.kinova import TRAIN_CURRENT, TRAIN_TORQUE, VALIDATE, motors_yaml, real_dir, write_datasets

__all__ = ["setup", "defaults", "grid", "cad_and_ols", "GRID_CUTOFFS", "GRID_FRICTION", "GRID_BOUNDS",
           "GRID_CONSISTENCY"]

GRID_CUTOFFS = (5.0, 8.0, 12.0, 20.0, 40.0)
VALIDATION_TRIM_S = 0.6
GRID_FRICTION = (("fv", "fc"), ("fv", "fc", "fo"), ("fv", "fc", "fo", "Ia"))
GRID_BOUNDS = ("none", "30%", "100%", "300%")
GRID_CONSISTENCY = ("none", "lmi")


def setup(kind: str, folder: Path):
    """(robot, train files, validation files) for ``kind`` = current or sensor."""
    from sysid.model import load_robot

    src = real_dir()
    motors = motors_yaml(folder)
    if kind == "current":
        robot = load_robot(src / "gen3_7dof.urdf", motors=motors, joints=[])
        train = write_datasets(folder, TRAIN_CURRENT, "current")
    else:
        # joint 7's torque sensor is dead: identify joints 1-6, joint 7 locked (it moves: a named warning)
        robot = load_robot(src / "gen3_7dof.urdf", motors=motors, joints=[f"joint_{k}" for k in range(1, 7)])
        train = write_datasets(folder, TRAIN_TORQUE, "sensor")
    return robot, train, write_datasets(folder, VALIDATE, kind)


def defaults(robot, train, validate):
    """sysid's defaults: (held-out relative error, result, extra); the validation runs processed with
    the fit's cut-off and delay."""
    from sysid.estimation import FitSettings, identify

    result, extra = identify(robot, train, validate, FitSettings())
    pre = extra["preprocessing"]
    va = _normal_equations(result.regressor, validate, pre["cutoff_hz"], VALIDATION_TRIM_S, pre.get("delay_s", 0.0))
    return _relative(va, result.phi), result, extra


def _normal_equations(regressor, files, cutoff, trim_s=None, delay_s: float = 0.0):
    from sysid.dataset import read_dataset
    from sysid.estimation import dataset_normal_equations, uniform_dt
    from sysid.estimation.pipeline import FitSettings

    out = []
    for path in files:
        ds = read_dataset(path)
        dt = uniform_dt(ds.t, str(path))
        spec = FitSettings(cutoff_hz=cutoff, trim_s=trim_s, delay=delay_s).preprocessing(dt)
        out.append(dataset_normal_equations(regressor, ds, spec, dt))
    return out


def _sum(nes):
    total = nes[0]
    for ne in nes[1:]:
        total = total + ne
    return total


def _relative(nes, phi) -> float:
    return float(np.mean([math.sqrt(np.sum(ne.ssr(phi, raw=True)) / np.sum(ne.ttt_raw)) for ne in nes]))


def grid(robot, train, validate, progress=None) -> list[dict]:
    """Every combination of the grid, fitted with a fixed prior of 0 (the grid is what a user
    would try by hand): rows of {cutoff, friction, bounds, consistency, error}."""
    from sysid.errors import SysidError
    from sysid.estimation import FitOptions, fit_normal_equations
    from sysid.estimation.pipeline import _bounds
    from sysid.regressor.friction import FrictionModel
    from sysid.regressor.regressor import Regressor

    rows = []
    for cutoff, friction in itertools.product(GRID_CUTOFFS, GRID_FRICTION):
        reg = Regressor(robot, FrictionModel.uniform(robot.joints, friction))
        tr = _sum(_normal_equations(reg, train, cutoff))
        va = _normal_equations(reg, validate, cutoff, VALIDATION_TRIM_S)
        for bounds, consistency in itertools.product(GRID_BOUNDS, GRID_CONSISTENCY):
            row = {"cutoff": cutoff, "friction": ",".join(friction), "bounds": bounds, "consistency": consistency}
            try:
                fit = fit_normal_equations(reg, tr, _bounds(reg, bounds), FitOptions(consistency=consistency),
                                           base=reg.base)
                row["error"] = _relative(va, fit.phi)
            except SysidError as exc:
                row["error"], row["failed"] = math.inf, str(exc)
            rows.append(row)
            if progress:
                progress(row)
    return rows


def cad_and_ols(robot, train, validate, cutoff: float) -> dict:
    """The CAD model (URDF values, friction zero) and a plain unconstrained least squares
    (numpy lstsq on the summed normal equations, minimum norm) at the given cut-off."""
    from sysid.regressor.friction import DEFAULT_TERMS, FrictionModel
    from sysid.regressor.regressor import Regressor

    reg = Regressor(robot, FrictionModel.uniform(robot.joints, DEFAULT_TERMS))
    tr = _sum(_normal_equations(reg, train, cutoff))
    va = _normal_equations(reg, validate, cutoff, VALIDATION_TRIM_S)
    a, b, _ = tr.weighted()
    phi_ols = np.linalg.lstsq(a, b, rcond=1e-12)[0]
    return {"cad": _relative(va, reg.nominal()), "ols": _relative(va, phi_ols)}


def main(kind: str) -> None:  # pragma: no cover - a script
    with tempfile.TemporaryDirectory() as tmp:
        robot, train, validate = setup(kind, Path(tmp))
        err, result, extra = defaults(robot, train, validate)
        cutoff = extra["preprocessing"]["cutoff_hz"]
        print(f"{kind}: defaults {100 * err:.2f} % (cut-off {cutoff} Hz, prior {result.options.prior}, delay "
              f"{1e3 * extra['delay']['delay_s']:.3g} ms)", flush=True)
        ref = cad_and_ols(robot, train, validate, cutoff)
        ref20 = cad_and_ols(robot, train, validate, 20.0)
        print(f"{kind}: CAD {100 * ref['cad']:.2f} %, OLS {100 * ref['ols']:.2f} % (at {cutoff} Hz), "
              f"OLS at 20 Hz {100 * ref20['ols']:.2f} %", flush=True)
        rows = grid(robot, train, validate, lambda r: print(r, flush=True) if "-v" in sys.argv else None)
        rows.sort(key=lambda r: r["error"])
        for r in rows[:10]:
            print(f"  {100 * r['error']:.2f} %  cutoff {r['cutoff']:g}  friction {r['friction']:<12} "
                  f"bounds {r['bounds']:<5} consistency {r['consistency']}", flush=True)
        print(f"{kind}: defaults / best = {err / rows[0]['error']:.3f}", flush=True)


if __name__ == "__main__":  # pragma: no cover
    main(sys.argv[1] if len(sys.argv) > 1 else "current")
