"""The delay of the current channel: simulated ever6 with a current lag, the real Kinova logs, the cost.

``python -m tests.delay_table sim [LAG_MS] [AR1]`` records ever6 with the paper's excitation (train
seed 0, validation seed 1, 100 Hz) with a first-order current lag of time constant LAG_MS
(default 2) and AR(1) current noise of coefficient AR1 per driver tick (default 0.9), fits it
with ``--delay off`` and ``--delay auto`` (every other option the defaults) and prints the
validation RMSE of each fit, of the true parameters on each fit's own processed validation
samples, and the noise floor. ``kinova current|sensor``: the defaults with ``--delay off`` and
``auto`` on the real Kinova Gen3 logs (held-out relative error as in :mod:`tests.kinova_grid`).
``mujoco``: the cross-engine UR5 of ``tests/integration/test_mujoco_cross_engine.py`` (no lag) with each
setting. ``cost``: the wall time of the default fit of the bench's 60 s, 1 kHz log with each setting.
The slow test ``tests/integration/test_delay_lag.py`` asserts the simulated case.
"""

from __future__ import annotations

import json
from dataclasses import replace
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

__all__ = ["record_lagged", "fit_and_truth", "kinova", "mujoco", "cost"]


def record_lagged(folder: Path, lag_ms: float, color: float) -> tuple[Path, Path]:
    """(train, validation) ever6 recordings of the paper's excitation with the given sensor faults."""
    from sysid_cli.app import main

    import contextlib
    import io

    traj = folder / "traj.csv"
    if not traj.exists():
        with contextlib.redirect_stdout(io.StringIO()):
            assert main(["excite", "ever6", "--preset", "paper", "-o", str(traj), "--json"]) == 0
    out = []
    for name, seed in (("train", "0"), ("val", "1")):
        path = folder / f"{name}_lag{lag_ms:g}_ar{color:g}.mcap"
        if not path.exists():
            assert main(["record", "ever6", str(traj), "-o", str(path), "-q", "--seed", seed,
                         "--current-lag-ms", f"{lag_ms:g}", "--noise-color", f"{color:g}"]) == 0
        out.append(path)
    return out[0], out[1]


def fit_and_truth(train: Path, val: Path, delay: str, folder: Path, extra: tuple[str, ...] = ()) -> dict:
    """The default fit with ``--delay delay`` (and the ``sysid fit`` options ``extra``, e.g. another
    method's): its validation RMSE, the truth's on the same processed samples (the fit's cut-off
    and delay), the delay found and the noise floor [N·m]."""
    from sysid.dataset import read_dataset
    from sysid.estimation import dataset_normal_equations, uniform_dt
    from sysid.estimation.fit import metrics_of
    from sysid.signals import Preprocessing
    from sysid_cli.app import main

    import contextlib
    import io

    out = folder / f"params_{train.stem}_{delay}{'_'.join(('',) + extra).replace('-', '')}.json"
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(["fit", "ever6", str(train), "--validate", str(val), "-o", str(out), "--delay", delay, "-q",
                     "--json", *extra]) == 0
    params = json.loads(out.read_text())
    fit = params["fit"]
    ds = read_dataset(val)
    meta = ds.metadata
    truth = meta["truth"]["parameters"]
    from sysid.model import load_robot
    from sysid.regressor import Regressor

    regressor = Regressor(load_robot("ever6"))
    assert tuple(truth["names"]) == regressor.names and [p["name"] for p in params["parameters"]] == \
        list(regressor.names)
    pre = fit["validation_inputs"][0]["preprocessing"]
    spec = Preprocessing(**{k: pre[k] for k in ("cutoff_hz", "order", "decimate", "velocity", "trim_s", "torque",
                                                "delay_s")})
    dt = uniform_dt(ds.t, str(val))
    ne = dataset_normal_equations(regressor, ds, spec, dt)
    lag = meta["noise"]["current_lag_delay_s"]  # the truth with the lag's own delay undone, at the fit's cut-off
    ne_lag = dataset_normal_equations(regressor, ds, replace(spec, delay_s=lag), dt)
    floor = np.array(meta["torque_noise_floor_Nm"])
    return {"delay": delay, "delay_s": fit["delay"]["delay_s"], "lag_delay_s": meta["noise"]["current_lag_delay_s"],
            "rmse": fit["validation"][0]["rmse_total"],
            "truth_rmse": metrics_of(ne, np.array(truth["values"])).rmse_total,
            "truth_at_lag_rmse": metrics_of(ne_lag, np.array(truth["values"])).rmse_total,
            "fit_rmse_here": metrics_of(ne, np.array([p["value"] for p in params["parameters"]])).rmse_total,
            "floor": float(np.sqrt(np.mean(floor**2))), "cutoff_hz": pre["cutoff_hz"],
            "prior": fit["selection"]["prior"]}


def sim(lag_ms: float = 2.0, color: float = 0.9) -> list[dict]:  # pragma: no cover - a script
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        train, val = record_lagged(folder, lag_ms, color)
        rows = [fit_and_truth(train, val, d, folder) for d in ("off", "auto")]
    print(f"ever6, paper excitation, 100 Hz, current lag {lag_ms:g} ms (first-order; 0 Hz group delay "
          f"{1e3 * rows[0]['lag_delay_s']:.3f} ms at the 1 kHz driver rate), AR(1) noise coefficient {color:g} "
          f"per driver tick; noise floor {rows[0]['floor']:.4f} N·m")
    for r in rows:
        print(f"  --delay {r['delay']:<4}: delay {1e3 * r['delay_s']:6.3f} ms, cut-off {r['cutoff_hz']:g} Hz, prior "
              f"{r['prior']:g}: validation RMSE {r['rmse']:.4f} N·m; truth on the same samples "
              f"{r['truth_rmse']:.4f} N·m (ratio {r['rmse'] / r['truth_rmse']:.3f}), "
              f"{r['rmse'] / r['floor']:.3f}x the floor; truth with the lag's delay undone "
              f"{r['truth_at_lag_rmse']:.4f} N·m")
    return rows


def kinova(kind: str) -> list[dict]:  # pragma: no cover - a script
    """The defaults with --delay off and auto on the Kinova logs: held-out relative error, delay found."""
    from sysid.estimation import FitSettings, identify
    from tests.kinova_grid import VALIDATION_TRIM_S, _relative, setup

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        robot, train, validate = setup(kind, Path(tmp))
        for delay in ("off", "auto"):
            start = time.perf_counter()
            result, extra = identify(robot, train, validate, FitSettings(delay=delay))
            wall = time.perf_counter() - start
            va = _validation(result.regressor, validate, extra, VALIDATION_TRIM_S)
            record = extra["delay"]
            rows.append({"delay": delay, "delay_s": record["delay_s"], "error": _relative(va, result.phi),
                         "wall_s": wall, "record": record, "cutoff_hz": extra["preprocessing"]["cutoff_hz"],
                         "prior": result.options.prior})
            print(f"kinova {kind}: --delay {delay:<4}: delay {1e3 * record['delay_s']:.3f} ms, cut-off "
                  f"{rows[-1]['cutoff_hz']:g} Hz, prior {rows[-1]['prior']:g}: held-out "
                  f"{100 * rows[-1]['error']:.2f} % "
                  f"({wall:.1f} s); {record['reason']}", flush=True)
            if delay == "auto":
                print("  scores tried [s -> N·m]: " + ", ".join(f"{k}: {v:.5g}" for k, v in
                                                               record.get("scores_rmse_Nm", {}).items()), flush=True)
    return rows


def mujoco() -> list[dict]:  # pragma: no cover - a script
    """The MuJoCo cross-engine UR5 (100 Hz, 30 s, no lag) with --delay off and auto: held-out RMSE, truth's."""
    from sysid.estimation import FitSettings
    from tests.integration.test_mujoco_cross_engine import _cross_engine

    rows = []
    for delay in ("off", "auto"):
        with tempfile.TemporaryDirectory() as tmp:
            out = _cross_engine(Path(tmp), 100.0, 30.0, settings=FitSettings(delay=delay))
        rows.append({"delay": delay, "delay_s": out["delay"]["delay_s"], "rmse": out["identified"].rmse_total,
                     "truth_rmse": out["reference"].rmse_total})
        print(f"UR5 from MuJoCo: --delay {delay:<4}: delay {1e3 * rows[-1]['delay_s']:.3f} ms, held-out RMSE "
              f"{rows[-1]['rmse']:.4g} N·m, truth {rows[-1]['truth_rmse']:.4g} N·m; {out['delay']['reason']}",
              flush=True)
    return rows


def _validation(regressor, files, extra, trim_s):
    """The validation files' sums with the fit's preprocessing (cut-off and delay), trimmed as the grid's."""
    from sysid.dataset import read_dataset
    from sysid.estimation import dataset_normal_equations, uniform_dt
    from sysid.estimation.pipeline import FitSettings

    pre = extra["preprocessing"]
    out = []
    for path in files:
        ds = read_dataset(path)
        dt = uniform_dt(ds.t, str(path))
        spec = FitSettings(cutoff_hz=pre["cutoff_hz"], trim_s=trim_s, delay=pre.get("delay_s", 0.0)).preprocessing(dt)
        out.append(dataset_normal_equations(regressor, ds, spec, dt))
    return out


def cost(repeats: int = 3) -> dict:  # pragma: no cover - a script
    """Wall time [s] of the default fit of the bench's 60 s, 1 kHz Panda log, --delay off and auto interleaved."""
    from sysid.bench.data import SyntheticLog, write_synthetic_log
    from sysid.estimation import FitSettings
    from sysid.model import load_robot
    from sysid.pipeline import run_fit
    from sysid.threads import usable_cores

    from sysid.model.registry import DEMO_ROBOT

    robot = load_robot(DEMO_ROBOT, joints=[])  # the bench's robot, all joints (sysid.bench.suite)
    times: dict[str, list[float]] = {"off": [], "auto": []}
    cpu: dict[str, list[float]] = {"off": [], "auto": []}  # this process's and its forked workers' CPU [s]
    with tempfile.TemporaryDirectory() as tmp:
        path = write_synthetic_log(robot, SyntheticLog(60.0, 1000.0, seed=1), Path(tmp) / "fit.mcap")
        for _ in range(repeats):
            for delay in ("off", "auto"):
                start, used = time.perf_counter(), _cpu()
                summary = run_fit(robot, [path], [], FitSettings(workers=usable_cores(), delay=delay),
                                  Path(tmp) / f"p_{delay}.json", progress=False)
                times[delay].append(time.perf_counter() - start)
                cpu[delay].append(_cpu() - used)
                if _ == 0:
                    tried = summary["delay"].get("scores_rmse_Nm", {})
                    print(f"  {delay}: delay {1e3 * summary['delay']['delay_s']:.3f} ms, train RMSE "
                          f"{summary['rmse_total']:.5f} N·m" + (f", delays scored {len(tried)}" if tried else ""),
                          flush=True)
    best = {k: min(v) for k, v in times.items()}
    used = {k: min(v) for k, v in cpu.items()}
    print(f"{robot.name} 60 s at 1 kHz, default fit: --delay off {best['off']:.2f} s, auto {best['auto']:.2f} s "
          f"(ratio {best['auto'] / best['off']:.2f}; min of {repeats}, interleaved); CPU {used['off']:.2f} s against "
          f"{used['auto']:.2f} s (ratio {used['auto'] / used['off']:.2f})")
    return {**best, "cpu_off": used["off"], "cpu_auto": used["auto"]}


def _cpu() -> float:
    """User + system CPU time [s] of this process and its waited-for children (the forked workers)."""
    import resource

    return sum(resource.getrusage(who).ru_utime + resource.getrusage(who).ru_stime
               for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN))


if __name__ == "__main__":  # pragma: no cover
    what = sys.argv[1] if len(sys.argv) > 1 else "sim"
    if what == "sim":
        sim(*(float(a) for a in sys.argv[2:4]))
    elif what == "kinova":
        kinova(sys.argv[2] if len(sys.argv) > 2 else "current")
    elif what == "cost":
        cost()
    elif what == "mujoco":
        mujoco()
    else:
        raise SystemExit("usage: python -m tests.delay_table sim [LAG_MS] [AR1] | kinova current|sensor | mujoco "
                         f"| cost (got {what!r})")
