"""The README's comparison of estimation settings: ``python -m tests.method_comparison sim|ur5|kinova``.

One row per case, one column per setting, every other option the defaults:

- ``defaults``: least squares, Euclidean prior, ``--delay auto`` (kept only when it beats none
  on every held-out fold of the training data);
- ``entropic``: ``--prior-metric entropic``;
- ``no-delay``: ``--delay off``;
- ``idim-iv`` and ``didim``: ``--method idim-iv|didim`` (the simulator's recorded controller; not
  on the Kinova logs, which state none: ``python -m tests.methods_table kinova`` runs IDIM-IV with
  an assumed loop).

Cases: ``sim``, ever6 recorded with a 2 ms first-order current lag and AR(1) current noise (0.9
per driver tick), the paper excitation at 100 Hz, validated on another noise seed
(:mod:`tests.delay_table`); the figure is the validation RMSE [N·m], with the true parameters'
on the same processed samples. ``ur5``: the MuJoCo cross-engine UR5 (100 Hz, 30 s, 0.5 N·m noise,
``tests/integration/test_mujoco_cross_engine.py``): held-out RMSE against the noise-free torque
[N·m], and the truth's. ``kinova``: the Kinova Gen3 current and torque-sensor logs, held-out
relative error as :mod:`tests.kinova_grid` scores it.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

__all__ = ["SETTINGS", "sim", "ur5", "kinova"]

#: Column -> the ``sysid fit`` options it adds to the defaults.
SETTINGS: dict[str, tuple[str, ...]] = {
    "defaults": (), "entropic": ("--prior-metric", "entropic"), "no-delay": ("--delay", "off"),
    "idim-iv": ("--method", "idim-iv"), "didim": ("--method", "didim"),
}


def sim() -> None:  # pragma: no cover - a script
    from tests.delay_table import fit_and_truth, record_lagged

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        train, val = record_lagged(folder, 2.0, 0.9)
        for name, extra in SETTINGS.items():
            delay = "off" if name == "no-delay" else "auto"
            extra = () if name == "no-delay" else extra
            try:
                r = fit_and_truth(train, val, delay, folder, extra)
            except AssertionError:  # the command exited non-zero (a method that did not converge: 3)
                print(f"sim {name}: the fit did not succeed", flush=True)
                continue
            print(f"sim {name}: validation RMSE {r['rmse']:.4f} N·m, truth on the same samples "
                  f"{r['truth_rmse']:.4f} N·m (ratio {r['rmse'] / r['truth_rmse']:.3f}); delay "
                  f"{1e3 * r['delay_s']:.3f} ms, cut-off {r['cutoff_hz']:g} Hz, prior {r['prior']:g}", flush=True)


def _settings(name: str):
    from sysid.estimation import FitOptions, FitSettings

    if name == "entropic":
        return FitSettings(options=FitOptions(consistency="lmi", prior_metric="entropic"))
    return FitSettings(delay="off") if name == "no-delay" else FitSettings()


def ur5() -> None:  # pragma: no cover - a script
    from tests.integration.test_mujoco_cross_engine import _cross_engine

    for name in ("defaults", "entropic", "no-delay"):
        with tempfile.TemporaryDirectory() as tmp:
            out = _cross_engine(Path(tmp), 100.0, 30.0, settings=_settings(name))
        print(f"ur5 {name}: held-out RMSE {out['identified'].rmse_total:.4f} N·m, truth "
              f"{out['reference'].rmse_total:.4f} N·m", flush=True)
    print("ur5 idim-iv/didim: python -m tests.methods_table ur5 (no recorded controller: an assumed PID)")


def kinova() -> None:  # pragma: no cover - a script
    from sysid.estimation import identify
    from tests.delay_table import _validation
    from tests.kinova_grid import VALIDATION_TRIM_S, _relative, setup

    for kind in ("current", "sensor"):
        with tempfile.TemporaryDirectory() as tmp:
            robot, train, validate = setup(kind, Path(tmp))
            for name in ("defaults", "entropic", "no-delay"):
                result, extra = identify(robot, train, validate, _settings(name))
                va = _validation(result.regressor, validate, extra, VALIDATION_TRIM_S)  # with the fit's delay
                print(f"kinova {kind} {name}: held-out {100 * _relative(va, result.phi):.2f} % (cut-off "
                      f"{extra['preprocessing']['cutoff_hz']:g} Hz, prior {result.options.prior:g}, delay "
                      f"{1e3 * extra['delay']['delay_s']:.3g} ms)", flush=True)


if __name__ == "__main__":  # pragma: no cover
    {"sim": sim, "ur5": ur5, "kinova": kinova}[sys.argv[1] if len(sys.argv) > 1 else "sim"]()
