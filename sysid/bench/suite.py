"""``sysid bench``: every hot path against its floor, measured in one run on this machine.

Measurements (ever6, all 12 joints, synthetic 1 kHz data, see :mod:`sysid.bench.data`):

=============================== =====================================================================
key                             what
=============================== =====================================================================
regressor_ratio                 ``dataset_normal_equations`` (filter, regressor, parallel filter, sums;
                                default preprocessing at 1 kHz) per raw sample, over the bare
                                ``computeJointTorqueRegressor`` call per sample (:mod:`.floors`);
                                the details also give the ratio with the pinocchio backend
replay_ratio                    ``replay_observer`` per sample over the bare crba + Coriolis + gravity calls
replay_realtime_factor_1khz     seconds of a 1 kHz log the observer replays per wall second
qp_speedup_vs_bvls              scipy BVLS time over the CasADi QP time, same problem (the fit's)
sim_realtime_factor             simulated seconds per wall second of ``sysid record`` (1 kHz drivers/log)
fit_60s_seconds                 wall time of ``sysid fit`` (library call, default options, ``--workers auto``)
                                on a 60 s log; the details give its explicit twin (the options it chose)
fit_default_over_explicit       the largest over 12 s, 60 s and 300 s logs (12 s only with quick) of
                                ``sysid fit`` with defaults over the same fit given the cut-off and prior
                                they chose, child processes, ``--workers auto`` (:mod:`.default_cost`;
                                the details give each length, its samples, parameters and process tree)
fit_1h_peak_rss_mb              peak RSS of ``sysid fit`` in a child process on a 1 h log (not with quick)
fit_rss_growth_ratio            the same on a 4 h log over the 1 h figure, both in this run (not with
                                quick); the details give the growth in MB per hour of log
record_rss_ratio                peak RSS of ``sysid record --rate 1000`` (child process) of a 600 s design
                                over that of a 60 s one (not with quick; :mod:`.record_memory`)
excite_1khz_over_100hz          wall time of ``sysid excite --rate 1000`` of a 300 s design over the same
                                design at 100 Hz (child processes; :mod:`.excite_rate`)
clearance_ratio                 ``check_clearance`` per sample (12-joint ever6, 100 Hz) over the bare
                                ``coal.distance`` calls of its pairs (:mod:`.clearance`)
idim_iv_over_ols                ``sysid fit --method idim-iv`` over ``--method ols`` on the same simulated
                                recording (default joints, 100 Hz, ``methods_s``; :mod:`.methods`)
didim_over_ols                  the same for ``--method didim``
=============================== =====================================================================

Each timing is the minimum over ``repeats`` runs, the measured path and its floor alternating,
so both see the same machine load. The report (:meth:`BenchReport.to_dict`) always has every
key (``null`` when skipped), sorted, with a schema name, for trend tracking.

``SYSID_BENCH_SCALE`` (a factor in (0, 1]) shrinks every data size, for tests; the report
records the scale and the sizes used.
"""

from __future__ import annotations

import contextlib
import datetime
import json
import math
import os
import platform
import resource
import tempfile
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sysid import __version__
from sysid.bench.data import SyntheticLog, synthetic_dataset, write_synthetic_log
from sysid.bench.floors import aba_floor, best_time, observer_floor, regressor_floor
from sysid.bench.memory import compile_sysid, run_child_sampled, sysid_command
from sysid.bench.sizes import BenchSizes, sizes_from_env

__all__ = ["BenchSizes", "BenchReport", "KEYS", "SCHEMA", "TARGETS", "fit_peak_memory", "run_bench", "sizes_from_env"]

SCHEMA = "sysid.bench/1"
#: The headline figures, in report order.
KEYS: tuple[str, ...] = ("regressor_ratio", "replay_ratio", "replay_realtime_factor_1khz", "qp_speedup_vs_bvls",
                         "sim_realtime_factor", "fit_60s_seconds", "fit_default_over_explicit", "clearance_ratio",
                         "excite_1khz_over_100hz", "idim_iv_over_ols", "didim_over_ols", "fit_1h_peak_rss_mb",
                         "fit_rss_growth_ratio", "record_rss_ratio")
#: The targets for ever6 on a 2-core machine: key -> (comparison, value).
TARGETS: dict[str, tuple[str, float]] = {"regressor_ratio": ("<=", 1.5), "replay_ratio": ("<=", 1.5),
                                         "replay_realtime_factor_1khz": (">=", 200.0), "fit_60s_seconds": ("<=", 3.0),
                                         "fit_default_over_explicit": ("<=", 1.3),
                                         "fit_1h_peak_rss_mb": ("<=", 300.0), "fit_rss_growth_ratio": ("<=", 1.1),
                                         "record_rss_ratio": ("<=", 1.1), "excite_1khz_over_100hz": ("<=", 2.0),
                                         "clearance_ratio": ("<=", 1.5)}
_RATE = 1000.0  # Hz, every benchmark log


@dataclass(frozen=True)
class BenchReport:
    """The outcome of one bench run.

    Attributes:
        results: every key of :data:`KEYS` -> value (None when skipped).
        details: per measurement, the raw timings [s], per-sample costs [µs] and floors.
        machine: CPU, cores, memory, load and library versions.
        sizes: the sizes used.
        quick: whether the peak-memory runs were skipped.
        created: UTC time of the run (ISO 8601).
    """

    results: dict[str, float | None]
    details: dict[str, dict]
    machine: dict[str, object]
    sizes: BenchSizes
    quick: bool
    created: str = field(default_factory=lambda: datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"))

    def targets(self) -> dict[str, dict]:
        """Per targeted key: the target text and whether it is met (None when not measured, or
        measured on shrunk sizes: fixed costs then weigh more and the targets do not apply)."""
        out = {}
        for key, (op, value) in TARGETS.items():
            got = self.results.get(key)
            met = None if got is None or self.sizes.scale != 1.0 else (got <= value if op == "<=" else got >= value)
            out[key] = {"target": f"{op} {value:g}", "met": met}
        return out

    def to_dict(self) -> dict:
        """The ``--json`` object: every key always present."""
        sizes = {k: getattr(self.sizes, k) for k in ("accumulate_s", "replay_s", "sim_s", "fit_s", "memory_s",
                                                       "memory_long_s", "choice_s", "record_s", "repeats", "scale")}
        from sysid.model.registry import DEMO_ROBOT

        return {"schema": SCHEMA, "sysid_version": __version__, "created": self.created, "robot": DEMO_ROBOT,
                "joints": 12, "data": "synthetic: nominal-model torque on a random Fourier excitation plus noise, 1 kHz",
                "quick": self.quick, "sizes": sizes, "machine": self.machine,
                **{k: self.results.get(k) for k in KEYS}, "targets": self.targets(), "details": self.details}

    def text(self) -> str:
        """The human summary."""
        lines = [f"sysid bench ({'quick, ' if self.quick else ''}scale {self.sizes.scale:g}, best of "
                 f"{self.sizes.repeats}) on {self.machine.get('cpu')} x{self.machine.get('cpus')}"]
        if self.sizes.scale != 1.0:
            lines.append("  (shrunk sizes: targets are judged at scale 1 only)")
        targets = self.targets()
        for key in KEYS:
            value = self.results.get(key)
            shown = "skipped" if value is None else f"{value:.4g}"
            target = targets.get(key)
            verdict = "" if target is None else f"  target {target['target']}: " + (
                "-" if target["met"] is None else ("met" if target["met"] else "NOT met"))
            lines.append(f"  {key:<28} {shown:>10}{verdict}")
        return "\n".join(lines)


def machine_info() -> dict[str, object]:
    """What the numbers depend on: CPU, cores available, memory, load, library versions."""
    import casadi
    import pinocchio
    import scipy

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as handle:
            cpu = next((line.split(":", 1)[1].strip() for line in handle if line.startswith("model name")), cpu)
    except OSError:
        pass
    mem = None
    try:
        with open("/proc/meminfo", encoding="utf-8") as handle:
            kb = next(int(line.split()[1]) for line in handle if line.startswith("MemTotal"))
        mem = round(kb / 2**20, 1)
    except (OSError, StopIteration, ValueError):
        pass
    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return {"cpu": cpu, "cpus": cpus, "memory_gb": mem, "load_average_1min": round(os.getloadavg()[0], 2),
            "platform": platform.platform(), "python": platform.python_version(), "numpy": np.__version__,
            "scipy": scipy.__version__, "pinocchio": pinocchio.__version__, "casadi": casadi.__version__}


def _alternating(fns: dict[str, Callable[[], object]], repeats: int) -> dict[str, float]:
    """Best time [s] of each function, the functions run in turn ``repeats`` times."""
    best = {name: math.inf for name in fns}
    for _ in range(repeats):
        for name, fn in fns.items():
            best[name] = min(best[name], best_time(fn, 1))
    return best


@contextlib.contextmanager
def _regressor_backend(value: str) -> Iterator[None]:
    """SYSID_REGRESSOR_KERNEL set to ``value`` for the block (restored after)."""
    old = os.environ.get("SYSID_REGRESSOR_KERNEL")
    os.environ["SYSID_REGRESSOR_KERNEL"] = value
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("SYSID_REGRESSOR_KERNEL", None)
        else:
            os.environ["SYSID_REGRESSOR_KERNEL"] = old


def _accumulation(robot, ds, repeats: int) -> tuple[dict, dict, object]:
    from sysid.estimation.accumulate import dataset_normal_equations, default_chunk
    from sysid.regressor.kernel import backend_setting, compiled_kernel
    from sysid.regressor.regressor import Regressor
    from sysid.signals.filtering import Preprocessing

    regressor = Regressor(robot)
    dt = 1.0 / _RATE
    spec = Preprocessing.default_for(dt)
    ddq = np.gradient(ds.dq, dt, axis=0)
    start = time.perf_counter()
    kernel = None if backend_setting() == "pinocchio" else compiled_kernel(regressor)  # built (or loaded) once
    kernel_s = time.perf_counter() - start
    box: dict = {}
    floors: list[float] = []

    def accumulate() -> None:
        box["ne"] = dataset_normal_equations(regressor, ds, spec, dt)

    def accumulate_pinocchio() -> None:
        with _regressor_backend("pinocchio"):
            dataset_normal_equations(regressor, ds, spec, dt)

    fns = {"floor": lambda: floors.append(regressor_floor(robot.model, ds.q, ds.dq, ddq)), "accumulate": accumulate}
    if kernel is not None:
        fns["pinocchio"] = accumulate_pinocchio
    best = _alternating(fns, repeats)
    floor = min(floors)  # the floor's own loop, without the call overhead of _alternating
    n = ds.n_samples
    detail = {"samples": n, "accumulate_s": best["accumulate"], "floor_s": floor,
              "accumulate_us_per_sample": 1e6 * best["accumulate"] / n, "floor_us_per_sample": 1e6 * floor / n,
              "floor": "pin.computeJointTorqueRegressor per sample, plain loop",
              "regressor_backend": "compiled" if kernel is not None else "pinocchio",
              "kernel_build_or_load_s": kernel_s if kernel is not None else None,
              "pinocchio_backend_ratio": best["pinocchio"] / floor if kernel is not None else best["accumulate"] / floor,
              "compact_columns": regressor.layout.nnz, "window_samples": default_chunk(regressor),
              "preprocessing": spec.to_dict(dt)}
    return {"regressor_ratio": best["accumulate"] / floor}, detail, (regressor, box["ne"])


def _replay(robot, ds, repeats: int) -> tuple[dict, dict]:
    from sysid.runtime.dynamics import nominal_dynamics
    from sysid.runtime.observer import ObserverGains, replay_observer

    dynamics = nominal_dynamics(robot)
    gains = ObserverGains(np.full(robot.dof, 50.0))
    floors: list[float] = []
    best = _alternating({"floor": lambda: floors.append(observer_floor(dynamics.model, ds.q, ds.dq)),
                         "replay": lambda: replay_observer(dynamics, gains, ds.t, ds.q, ds.dq, ds.tau)}, repeats)
    floor = min(floors)
    n = ds.n_samples
    detail = {"samples": n, "replay_s": best["replay"], "floor_s": floor, "replay_us_per_sample": 1e6 * best["replay"] / n,
              "floor_us_per_sample": 1e6 * floor / n, "floor": "pin.crba + computeCoriolisMatrix + "
              "computeGeneralizedGravity per sample, plain loop", "floor_realtime_factor_1khz": n / _RATE / floor}
    return {"replay_ratio": best["replay"] / floor, "replay_realtime_factor_1khz": n / _RATE / best["replay"]}, detail


def _qp(regressor, ne, repeats: int) -> tuple[dict, dict]:
    from sysid.estimation.bounds import default_bounds
    from sysid.estimation.fit import fit_normal_equations
    from sysid.estimation.qp import solve_bvls, solve_qp

    bounds = default_bounds(regressor.names, regressor.nominal(), 0.3)
    problem = fit_normal_equations(regressor, ne, bounds).problem
    box: dict = {}
    best = _alternating({"bvls": lambda: box.__setitem__("bvls", solve_bvls(problem)),
                         "qp": lambda: box.__setitem__("qp", solve_qp(problem).x)}, repeats)
    scale = problem.scale
    diff = float(np.max(np.abs(box["qp"] - box["bvls"]) / scale))
    detail = {"parameters": len(problem.g), "qp_s": best["qp"], "bvls_s": best["bvls"], "solver": "qpoases",
              "max_scaled_difference": diff,
              "objective_qp": problem.objective(box["qp"]), "objective_bvls": problem.objective(box["bvls"])}
    return {"qp_speedup_vs_bvls": best["bvls"] / best["qp"]}, detail


def _sim(robot, seconds: float, workdir: Path, repeats: int) -> tuple[dict, dict]:
    from sysid.acquisition import SimSettings, make_plant, record_sim, sine_trajectory

    settings = SimSettings(rate=_RATE)
    traj = sine_trajectory(robot, seconds, rate=100.0, ramp=1.0)
    walls, floors = [], []
    plant = make_plant(robot, settings)
    ticks = int(round(seconds * settings.plant.driver_rate)) + 1
    for _ in range(repeats):
        walls.append(record_sim(robot, traj, workdir / "sim.mcap", settings).wall_time)
        floors.append(aba_floor(plant.truth.model, ticks * 4 * plant.substeps))
    detail = {"simulated_s": seconds, "wall_s": min(walls), "substeps": plant.substeps,
              "aba_calls_per_tick": 4 * plant.substeps, "floor": "pin.aba calls of RK4, plain loop",
              "floor_realtime_factor": seconds / min(floors)}
    return {"sim_realtime_factor": seconds / min(walls)}, detail


def _fit(robot, seconds: float, workdir: Path, repeats: int) -> tuple[dict, dict]:
    from sysid.bench.default_cost import given_delay, given_prior_metric
    from sysid.estimation import FitSettings
    from sysid.pipeline import run_fit

    log = SyntheticLog(seconds, _RATE, seed=1)
    start = time.perf_counter()
    path = write_synthetic_log(robot, log, workdir / "fit.mcap")
    generate = time.perf_counter() - start
    from sysid.threads import usable_cores

    workers = usable_cores()  # what `sysid fit` does by default (--workers auto)
    times, explicit_times = [], []
    summary: dict = {}
    params = workdir / "fit_params.json"
    load = round(os.getloadavg()[0], 2)
    for _ in range(repeats):  # the defaults, then the fit given the options they chose (its floor)
        start = time.perf_counter()
        summary = run_fit(robot, [path], [], FitSettings(workers=workers), params, progress=False)
        times.append(time.perf_counter() - start)
        fit = json.loads(params.read_text())["fit"]
        chosen = FitSettings(cutoff_hz=fit["preprocessing"]["cutoff_hz"], prior=fit["selection"]["prior"],
                             delay=given_delay(fit), prior_metric=given_prior_metric(fit), workers=workers)
        start = time.perf_counter()
        run_fit(robot, [path], [], chosen, workdir / "fit_explicit.json", progress=False)
        explicit_times.append(time.perf_counter() - start)
    detail = {"log_s": seconds, "samples": log.n_samples, "fit_s": min(times), "generate_s": generate,
              "explicit_fit_s": min(explicit_times), "workers": workers, "cutoff_hz": fit["preprocessing"]["cutoff_hz"],
              "prior": fit["selection"]["prior"], "load_average_before": load,
              "load_average_after": round(os.getloadavg()[0], 2),
              "file_mb": path.stat().st_size / 2**20, "rmse_total": summary.get("rmse_total"),
              "n_base": summary.get("n_base")}
    return {"fit_60s_seconds": min(times)}, detail


def _default_cost(robot, sizes: BenchSizes, workdir: Path, quick: bool) -> tuple[dict, dict]:
    from sysid.bench.default_cost import default_over_explicit

    lengths = sorted(set(sizes.choice_s[:1] if quick else sizes.choice_s))
    runs = {f"{s:g}s": default_over_explicit(robot, s, workdir, sizes.repeats) for s in lengths}
    return {"fit_default_over_explicit": max(r["ratio"] for r in runs.values())}, runs


def _peak_rss(robot, seconds: float, workdir: Path, name: str) -> tuple[dict, Path]:
    """Peak RSS of ``sysid fit`` (default options, a child process) on a synthetic log of ``seconds``."""
    log = SyntheticLog(seconds, _RATE, seed=2)
    start = time.perf_counter()
    path = write_synthetic_log(robot, log, workdir / f"{name}.mcap")
    generate = time.perf_counter() - start
    sampled = run_child_sampled(sysid_command("fit", robot.name, str(path), "--joints", "all", "-o",
                                              str(workdir / f"{name}.json"), "--json"),
                                timeout_s=max(3600.0, 0.5 * seconds), every_s=0.5)
    run = sampled.run
    detail = {"log_s": seconds, "samples": log.n_samples, "file_mb": path.stat().st_size / 2**20,
              "generate_s": generate, "fit_s": run.seconds, "peak_rss_mb": run.peak_rss_mb,
              "peak_tree_pss_mb": sampled.peak_tree_pss_mb, "peak_processes": sampled.peak_processes,
              "load_average_after": round(os.getloadavg()[0], 2)}
    return detail, path


def fit_peak_memory(robot, seconds: float, long_seconds: float, workdir: Path) -> tuple[dict, dict]:
    """Peak RSS of the fit of a ``seconds`` log and its growth to a ``long_seconds`` one, in one run."""
    short, short_path = _peak_rss(robot, seconds, workdir, "long")
    short_path.unlink()  # 1.4 GB per hour of log: one log on disk at a time (the longer one is kept)
    long, _ = _peak_rss(robot, long_seconds, workdir, "longer")
    growth = (long["peak_rss_mb"] - short["peak_rss_mb"]) / ((long_seconds - seconds) / 3600.0)
    detail = {**short, "long": long, "growth_mb_per_hour": growth,
              "bench_process_peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
              "how": f"os.wait4 ru_maxrss of `python -m sysid_cli.app fit {robot.name} LOG --joints all`, "
                     "the short log then the long one (same seed: the long log starts with the short one)"}
    return {"fit_1h_peak_rss_mb": short["peak_rss_mb"],
            "fit_rss_growth_ratio": long["peak_rss_mb"] / short["peak_rss_mb"]}, detail


def run_bench(quick: bool = False, sizes: BenchSizes | None = None, workdir: str | Path | None = None,
              progress: Callable[[str], None] | None = None) -> BenchReport:
    """Run every measurement and return the report.

    Args:
        quick: skip the peak-memory fits of the long logs and the recordings of the long designs.
        sizes: data sizes and repeats (default :func:`sizes_from_env`).
        workdir: folder for the generated logs (a temporary folder, removed after, when None).
        progress: called with the name of each step as it starts.
    """
    from sysid.model import load_robot
    from sysid.model.registry import DEMO_ROBOT

    sizes = sizes or sizes_from_env()
    say = progress or (lambda step: None)
    robot = load_robot(DEMO_ROBOT, joints=[])
    machine = machine_info()
    results: dict[str, float | None] = {k: None for k in KEYS}
    details: dict[str, dict] = {}
    with tempfile.TemporaryDirectory(prefix="sysid-bench-") as tmp:
        folder = Path(workdir) if workdir is not None else Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        # the timed children import sysid as an installed copy does, from byte code: a source checkout
        # under PYTHONDONTWRITEBYTECODE compiles every module it edited in each child otherwise, and
        # the defaults import more of them than their explicit twin (measured: 0.97 s against 0.64 s)
        say("byte-compiling sysid (as pip does at install)")
        details["byte_compiled"] = {"all_modules": compile_sysid()}
        say("regressor accumulation")
        ds = synthetic_dataset(robot, SyntheticLog(sizes.accumulate_s, _RATE, seed=0))
        found, details["regressor"], (regressor, ne) = _accumulation(robot, ds, sizes.repeats)
        results.update(found)
        say("QP against BVLS")
        found, details["qp"] = _qp(regressor, ne, sizes.repeats)
        results.update(found)
        say("observer replay")
        replay_ds = ds if sizes.replay_s == sizes.accumulate_s else synthetic_dataset(
            robot, SyntheticLog(sizes.replay_s, _RATE, seed=0))
        found, details["replay"] = _replay(robot, replay_ds, sizes.repeats)
        results.update(found)
        del ds, replay_ds
        say("simulator")
        found, details["sim"] = _sim(robot, sizes.sim_s, folder, sizes.repeats)
        results.update(found)
        say("fit of the short log")
        found, details["fit"] = _fit(robot, sizes.fit_s, folder, sizes.repeats)
        results.update(found)
        say("fit with defaults against the fit of the options they chose")
        found, details["default_over_explicit"] = _default_cost(robot, sizes, folder, quick)
        results.update(found)
        say("clearance check against bare coal distances")
        from sysid.bench.clearance import clearance_bench

        found, details["clearance"] = clearance_bench(max(1.0, 20.0 * sizes.scale), sizes.repeats)
        results.update(found)
        say(f"excite of a {sizes.excite_s:g} s design at 1 kHz against 100 Hz")
        from sysid.bench.excite_rate import excite_rate_ratio

        found, details["excite_rate"] = excite_rate_ratio(robot.name, sizes.excite_s, folder, sizes.repeats)
        results.update(found)
        say("estimation methods: IDIM-IV and DIDIM against least squares")
        from sysid.bench.methods import methods_bench

        found, details["methods"] = methods_bench(load_robot(DEMO_ROBOT), sizes.methods_s, folder, sizes.repeats)
        results.update(found)
        if not quick:
            say(f"peak memory of the fits of a {sizes.memory_s / 3600:g} h and a {sizes.memory_long_s / 3600:g} h log")
            found, details["memory"] = fit_peak_memory(robot, sizes.memory_s, sizes.memory_long_s, folder)
            results.update(found)
            say(f"peak memory of the 1 kHz recordings of a {sizes.record_s[0]:g} s and a {sizes.record_s[1]:g} s design")
            from sysid.bench.record_memory import record_rss_pair

            found, details["record_memory"] = record_rss_pair(robot.name, *sizes.record_s, folder)
            results.update(found)
    return BenchReport(results, details, machine, sizes, quick)
