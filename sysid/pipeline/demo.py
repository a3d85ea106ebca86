"""``sysid demo``: the whole pipeline on the bundled ever6, into one folder, with the report.

Stages (each the library function its command runs):

1. excite ``paper`` (Tables 1-2) and ``optimized`` (CasADi/IPOPT under a wall-time limit,
   25 s by default: the optimiser's gain flattens after ~10 s on ever6, κ 532 → ~4);
2. record both on the simulated robot (``train.mcap``: the optimised trajectory, noise seed 0;
   ``validation.mcap``: the paper trajectory, noise seed 1 — another trajectory and other
   noise, so validation RMSE is an honest figure);
3. fit (defaults of ``sysid fit``: bounded QP of eq. 7, 30 % bounds) with validation;
4. export params.yaml and the identified URDF (reloaded with pinocchio as a check);
5. record ``observer_test.mcap`` (the paper trajectory with known torque pulses, noise seed 2)
   and replay the momentum observer over it (``replay.mcap``);
6. the scenarios: alpha with and without α, handshake with variable and fixed reference, hug
   around 0.5 m and 0.3 m bodies (``scenario_*.mcap`` + ``scenario_*.admittance.csv``);
7. ``report.html`` (and ``report.pdf`` when asked), from the folder alone.

The folder is built in place and removed again if any stage fails (a previous demo folder is
set aside first and put back), so a failed run leaves nothing behind. ``demo.json`` records
settings, per-stage wall times, key figures and the environment.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import platform
import shutil
import time
from dataclasses import asdict, dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from sysid.errors import InputError, OutputPathError
from sysid.progress import StageProgress, StageTiming
from sysid.runtime.observer import MIN_OBSERVER_GAIN
from sysid.scenarios.registry import demo_runs as _scenario_demo_runs

__all__ = ["DEMO_SCHEMA", "MANIFEST", "DemoSpec", "DemoResult", "run_demo", "SCENARIO_RUNS"]

DEMO_SCHEMA = "sysid.demo/1"
#: The manifest a demo folder holds (and what marks a folder as a demo's).
MANIFEST = "demo.json"
#: (file stem, scenario name, spec overrides) of the built-in scenarios' demo runs (the demo itself
#: runs :func:`sysid.scenarios.demo_runs` of the registry as it is when it runs).
SCENARIO_RUNS: tuple[tuple[str, str, dict[str, Any]], ...] = _scenario_demo_runs()

@dataclass(frozen=True)
class DemoSpec:
    """What ``sysid demo`` runs.

    Attributes:
        output: the folder to create (or a previous demo folder to replace).
        time_limit_s: wall-time safety limit of the optimised excitation [s]: it only cuts the
            optimisation short (with a warning); the design stops after ``max_iter`` iterations,
            so two demos give the same files.
        max_iter: iterations of the excitation optimiser (5 in quick mode).
        periods: whole periods of each excitation (5 → 24 s recordings at 100 Hz).
        quick: a short run for tests (2 periods, 5 optimiser iterations, short scenarios); the
            figures are the same, the numbers are less telling.
        observer_gain: momentum-observer gain L [1/s] of the replay and the scenarios.
        pdf: also write report.pdf.
        report: write report.html at the end.
    """

    output: Path = Path("sysid-demo")
    time_limit_s: float = 300.0
    max_iter: int = 30
    periods: int = 5
    quick: bool = False
    observer_gain: float = 50.0
    pdf: bool = False
    report: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "output", Path(self.output))
        if not (math.isfinite(self.time_limit_s) and 1.0 <= self.time_limit_s <= 600.0):
            raise InputError(f"--time-limit must be 1..600 s, got {self.time_limit_s!r}")
        if isinstance(self.max_iter, bool) or int(self.max_iter) != self.max_iter or not 1 <= self.max_iter <= 500:
            raise InputError(f"--max-iter must be a whole number 1..500, got {self.max_iter!r}")
        if isinstance(self.periods, bool) or int(self.periods) != self.periods or not 1 <= self.periods <= 50:
            raise InputError(f"periods must be a whole number 1..50, got {self.periods!r}")
        if not (math.isfinite(self.observer_gain) and self.observer_gain >= MIN_OBSERVER_GAIN):
            raise InputError(f"observer gain must be >= {MIN_OBSERVER_GAIN:g} 1/s, got {self.observer_gain!r}; "
                             "typical: 20-100")

    @property
    def effective_periods(self) -> int:
        """Periods actually used (2 in quick mode)."""
        return min(self.periods, 2) if self.quick else self.periods

    @property
    def effective_max_iter(self) -> int:
        """Optimiser iterations actually used (at most 5 in quick mode)."""
        return min(self.max_iter, 5) if self.quick else self.max_iter

    @property
    def effective_time_limit_s(self) -> float:
        """The optimiser's wall-time safety limit (the same in quick mode: iterations bound it)."""
        return self.time_limit_s


@dataclass(frozen=True)
class DemoResult:
    """A finished demo.

    Attributes:
        folder: the output folder.
        files: role → path of every file written (``report``, ``params``, ``urdf``, ...).
        figures: the key numbers (condition numbers, RMSE, observer and scenario metrics).
        stages: per-stage wall times.
        wall_time_s: total wall time [s].
        warnings: warnings of the stages (fit, scenarios, report).
    """

    folder: Path
    files: dict[str, str]
    figures: dict[str, Any]
    stages: tuple[StageTiming, ...]
    wall_time_s: float
    warnings: tuple[str, ...] = field(default=())

    def summary(self) -> dict[str, Any]:
        """What ``sysid demo --json`` prints."""
        return {"output": str(self.folder), "files": self.files, "figures": self.figures,
                "wall_time_s": self.wall_time_s, "stages": [s.as_dict() for s in self.stages],
                "warnings": list(self.warnings)}

    def text(self) -> str:
        """A few lines for people."""
        f = self.figures
        lines = [f"sysid demo: {len(self.stages)} stages in {self.wall_time_s:.1f} s -> {self.folder}",
                 f"  excitation condition number: paper {f['condition_number_paper']:.4g}, optimized "
                 f"{f['condition_number_optimized']:.4g}",
                 f"  torque RMSE: train {f['rmse_train']:.4f} N·m, validation {f['rmse_validation']:.4f} N·m"]
        if "replay_tracking_rmse" in f:
            lines.append(f"  observer: tracking RMSE {f['replay_tracking_rmse']:.4f} N·m, delay "
                         f"{1e3 * f['replay_delay_s']:.0f} ms")
        lines.extend(f"  warning: {w}" for w in self.warnings[:8])
        for role in ("report", "pdf", "params", "urdf"):
            if role in self.files:
                lines.append(f"  {role}: {self.files[role]}")
        return "\n".join(lines)


def _prepare_folder(output: Path) -> Path | None:
    """Create the output folder; set a previous demo aside (returned) so a failure can restore it."""
    if not output.parent.is_dir():
        raise OutputPathError(f"-o {output}: parent folder {output.parent} does not exist; create it first")
    if output.exists() and not output.is_dir():
        raise OutputPathError(f"-o {output}: exists and is not a folder; choose a folder name")
    backup = None
    if output.is_dir() and any(output.iterdir()):
        if not (output / MANIFEST).is_file():
            raise OutputPathError(f"-o {output}: folder is not empty and holds no {MANIFEST} (not a sysid demo); "
                             "choose a new or empty folder")
        backup = output.with_name(f".{output.name}.previous-{os.getpid()}")
        output.rename(backup)
    output.mkdir(exist_ok=True)
    return backup


def _observer_pulses(duration: float, joints: tuple[str, ...]) -> list[str]:
    """Known external torques for the observer test: pulses on four joints, spread over the run."""
    picks = [(joints[0], 2.0, 0.15), (joints[-1], -1.0, 0.35), (joints[1], 1.5, 0.55), (joints[2], 0.8, 0.75)]
    width = max(0.5, min(2.0, 0.08 * duration))
    return [f"pulse:{j}:{amp:g}:{frac * duration:.2f}:{width:.2f}" for j, amp, frac in picks]


def _write_manifest(folder: Path, content: dict[str, Any]) -> None:
    from sysid.atomic import atomic_write_text
    from sysid.jsonable import to_jsonable

    atomic_write_text(folder / MANIFEST, json.dumps(to_jsonable(content), indent=2, default=str) + "\n")


def run_demo(spec: DemoSpec = DemoSpec(), progress: StageProgress | None = None) -> DemoResult:
    """Run the whole pipeline on ever6 into ``spec.output``.

    Args:
        spec: folder and settings.
        progress: stage display (None: silent).

    Returns:
        Files, key figures and timings.

    Raises:
        InputError: the folder cannot be used.
        SysidError: a stage failed (the folder is removed, a previous demo restored).
    """
    progress = progress or StageProgress(total=0, stream=None)
    progress.total = len(_scenario_demo_runs()) + 8 + int(spec.report)
    backup = _prepare_folder(spec.output)
    started = time.perf_counter()
    try:
        result = _run_stages(spec, progress, started)
    except BaseException:
        progress.abort()
        shutil.rmtree(spec.output, ignore_errors=True)
        if backup is not None:
            backup.rename(spec.output)
        raise
    if backup is not None:
        shutil.rmtree(backup, ignore_errors=True)
    return result


def _run_stages(spec: DemoSpec, progress: StageProgress, started: float) -> DemoResult:
    from sysid.acquisition import SimSettings, parse_tau_ext, record_sim
    from sysid.dataset import write_dataset
    from sysid.estimation import FitOptions, FitSettings
    from sysid.excitation import excite
    from sysid.export import export_params
    from sysid.model import load_robot
    from sysid.model.registry import DEMO_ROBOT
    from sysid.pipeline.fit_job import run_fit  # until the demo itself moves to sysid/pipeline
    from sysid.report.scenario_runs import admittance_csv_path, write_admittance_csv
    from sysid.scenarios import ScenarioSpec, get_scenario, run_scenario, scenario_dataset
    from sysid.validation import run_replay

    out = spec.output.resolve()
    robot = load_robot(DEMO_ROBOT)
    files: dict[str, str] = {}
    figures: dict[str, Any] = {}
    warnings: list[str] = []
    periods = spec.effective_periods

    designs = {}
    for preset in ("paper", "optimized"):
        label = (f"excite {preset} ({periods} periods" +
                 (f", optimisation limit {spec.effective_time_limit_s:g} s)" if preset == "optimized" else ")"))
        progress.start(f"excite_{preset}", label)
        path = out / f"traj_{preset}.csv"
        designs[preset] = excite(robot, path, preset, periods=periods, time_limit_s=spec.effective_time_limit_s,
                                 max_iter=spec.effective_max_iter)
        files[f"traj_{preset}"] = str(path)
        figures[f"condition_number_{preset}"] = designs[preset].quality.condition_number
        progress.finish(f"κ = {designs[preset].quality.condition_number:.4g}")

    recordings = {"train": ("optimized", 0), "validation": ("paper", 1)}
    for role, (preset, seed) in recordings.items():
        progress.start(f"record_{role}", f"record {role}.mcap ({preset} trajectory, noise seed {seed})")
        path = out / f"{role}.mcap"
        rec = record_sim(robot, designs[preset], path, SimSettings(seed=seed))  # the design in memory
        files[role] = str(path)
        progress.finish(f"{rec.duration:.1f} s of data")

    progress.start("fit", "fit params.json on train.mcap, validate on validation.mcap")
    params = out / "params.json"
    # the demo shows the physically consistent fit (every link a real body, the URDF valid); the
    # report lists what enforcing it cost against the box-bounded QP of eq. 7
    settings = FitSettings(options=FitOptions(consistency="lmi"))
    fit = run_fit(robot, [out / "train.mcap"], [out / "validation.mcap"], settings, params, progress=False)
    files["params"] = str(params)
    figures.update(rmse_train=fit["rmse_total"], rmse_validation=fit["validation"][0]["rmse_total"],
                   condition_number_fit=fit["condition_number"], physically_consistent=fit["physically_consistent"],
                   solver_status=fit["solver_status"])
    warnings.extend(f"fit: {w}" for w in fit["warnings"])
    progress.finish(f"RMSE train {fit['rmse_total']:.4f}, validation {figures['rmse_validation']:.4f} N·m")

    progress.start("export", "export params.yaml and the identified URDF")
    import pinocchio as pin

    export_params(params, "yaml", out / "params.yaml")
    urdf = out / f"{robot.name}_identified.urdf"
    export_params(params, "urdf", urdf)
    files.update(params_yaml=str(out / "params.yaml"), urdf=str(urdf))
    figures["urdf_nq"] = int(pin.buildModelFromUrdf(str(urdf)).nq)  # pinocchio loads it
    progress.finish(f"URDF loads in pinocchio, nq = {figures['urdf_nq']}")

    progress.start("record_observer", "record observer_test.mcap (paper trajectory + torque pulses, seed 2)")
    duration = designs["paper"].timing.duration
    pulses = _observer_pulses(duration, robot.joints)
    record_sim(robot, designs["paper"], out / "observer_test.mcap", SimSettings(seed=2),
               parse_tau_ext(pulses, robot.joints))
    files["observer_test"] = str(out / "observer_test.mcap")
    figures["observer_pulses"] = pulses
    progress.finish(f"{len(pulses)} pulses")

    progress.start("replay", "replay the momentum observer with params.json")
    replay = run_replay(robot, out / "observer_test.mcap", params, out / "replay.mcap", spec.observer_gain)
    files["replay"] = str(out / "replay.mcap")
    figures.update(replay_residual_rms=replay["residual_rms"])
    if "tracking_rmse" in replay:
        figures.update(replay_tracking_rmse=replay["tracking_rmse"], replay_delay_s=replay["delay_s"])
    progress.finish(f"tracking RMSE {replay.get('tracking_rmse', math.nan):.4f} N·m")

    for stem, name, overrides in _scenario_demo_runs():
        progress.start(stem, f"scenario {stem.removeprefix('scenario_').replace('_', ' ')}")
        duration = get_scenario(name).quick_duration_s if spec.quick else None
        sspec = ScenarioSpec(name=name, model="params", params=str(params), observer_gain=spec.observer_gain,
                             duration=duration, **overrides)
        result = run_scenario(sspec)
        path = out / f"{stem}.mcap"
        write_dataset(scenario_dataset(result), path)
        write_admittance_csv(result, admittance_csv_path(path))
        files[stem] = str(path)
        figures[stem] = {k: v for k, v in result.metrics.items() if not k.startswith("phase")}
        figures[stem]["goal"] = None if result.goal is None else result.goal.to_dict()
        warnings.extend(f"{stem}: {w}" for w in result.warnings)
        if result.goal is not None and not result.goal.met:  # a missed goal is never reported as success
            warnings.append(f"{stem}: missed its goal ({result.goal.text()})")
        progress.finish("" if result.goal is None else result.goal.text())

    manifest = {
        "schema": DEMO_SCHEMA, "robot": robot.name, "created_utc": datetime.now(timezone.utc).isoformat(),
        "settings": {**asdict(spec), "output": str(spec.output), "effective_periods": periods,
                     "effective_time_limit_s": spec.effective_time_limit_s,
                     "effective_max_iter": spec.effective_max_iter,
                     "recordings": {r: {"trajectory": p, "noise_seed": s} for r, (p, s) in recordings.items()},
                     "observer_test_pulses": pulses},
        "environment": _environment(),
        "files": {k: Path(v).name for k, v in files.items()},
        "figures": figures, "warnings": warnings,
        "stages": [t.as_dict() for t in progress.timings],
    }
    _write_manifest(out, manifest)
    files["manifest"] = str(out / MANIFEST)
    if spec.report:
        from sysid.report.report import write_report

        progress.start("report", "report.html" + (" and report.pdf" if spec.pdf else ""))
        written = write_report(out, out / "report.html", pdf=out / "report.pdf" if spec.pdf else None)
        files["report"] = str(out / "report.html")
        if spec.pdf:
            files["pdf"] = str(out / "report.pdf")
        warnings.extend(f"report: {w}" for w in written.warnings)
        progress.finish(f"{len(written.figure_ids)} figures")
    wall = time.perf_counter() - started
    manifest.update(stages=[t.as_dict() for t in progress.timings], wall_time_s=wall, warnings=warnings,
                    files={k: Path(v).name for k, v in files.items()})
    _write_manifest(out, manifest)
    return DemoResult(spec.output, files, figures, tuple(progress.timings), wall, tuple(warnings))


def _environment() -> dict[str, Any]:
    """Versions and machine: what a reviewer needs to compare wall times and numbers."""
    import numpy
    import pinocchio
    import scipy

    from sysid import __version__

    versions = {"sysid": __version__, "python": platform.python_version(), "numpy": numpy.__version__,
                "scipy": scipy.__version__, "pinocchio": pinocchio.__version__}
    with contextlib.suppress(ImportError):
        import casadi

        versions["casadi"] = casadi.__version__
    return {"versions": versions, "platform": platform.platform(), "cpu_count": os.cpu_count()}
