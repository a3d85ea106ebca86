"""`sysid record`: run a trajectory on a robot and write the dataset (default: simulated robot)."""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Annotated

import typer

from sysid_cli.common import (GOAL_MISSED, STOP, CollisionOpt, JointsOpt, JsonOpt, LockOpt, MotorsOpt, PackageDirOpt,
                              RobotArg, load_robot_from_cli, print_json, stop_code)

__all__ = ["register", "Progress"]


class Progress:
    """A one-line ``\\r`` progress display on stderr, at most five updates a second.

    Args:
        enabled: draw at all (off for --quiet or when stderr is not a terminal).
        label: text before the numbers.
    """

    def __init__(self, enabled: bool, label: str = "recording") -> None:
        self.enabled = enabled
        self.label = label
        self._last = 0.0
        self._drawn = False

    def __call__(self, done: int, total: int) -> None:
        now = time.monotonic()
        if not self.enabled or (done < total and now - self._last < 0.2):
            return
        self._last = now
        sys.stderr.write(f"\r{self.label}: {done}/{total} samples ({100.0 * done / total:5.1f} %)")
        sys.stderr.flush()
        self._drawn = True

    def close(self) -> None:
        """End the progress line."""
        if self._drawn:
            sys.stderr.write("\n")
            sys.stderr.flush()
            self._drawn = False


TrajArg = Annotated[
    Path, typer.Argument(help="Trajectory CSV (t, <joint>.q, <joint>.dq, <joint>.ddq; SI), e.g. from `sysid excite`.")
]
OutputOpt = Annotated[Path, typer.Option("-o", "--output", help="Dataset file to write (.mcap).")]
BackendOpt = Annotated[str, typer.Option(help="Recorder backend; 'sim' is the built-in simulated robot.")]
RateOpt = Annotated[float, typer.Option(help="Log rate [Hz]; must divide the driver rate (100 = the paper's 10 ms).")]
DriverRateOpt = Annotated[float, typer.Option(help="Driver (position loop, sensors) rate [Hz].")]
SeedOpt = Annotated[int, typer.Option(help="Seed of the measurement noise.")]
TruthSeedOpt = Annotated[
    int | None,
    typer.Option(help="Seed of the true robot; default 20240607, fixed, so every recording is the same robot."),
]
CurrentNoiseOpt = Annotated[float, typer.Option(help="Current noise standard deviation [A].")]
CurrentResOpt = Annotated[float, typer.Option(help="Current quantum [A] (0: none).")]
EncoderOpt = Annotated[int, typer.Option(help="Encoder counts per motor turn, after quadrature (0: perfect).")]
CurrentLagOpt = Annotated[float, typer.Option(
    "--current-lag-ms", help="Time constant τ [ms] of the first-order low-pass the drive reports its current through "
    "(cut-off 1/(2πτ): 2 ms is 80 Hz; it delays slow signals by ≈ τ); 0: none.")]
NoiseColorOpt = Annotated[float, typer.Option(
    "--noise-color", help="AR(1) coefficient in [0, 1) of the current noise per driver tick (0: white); "
    "--current-noise stays its stationary std, so the noise floor keeps its value.")]
BandwidthOpt = Annotated[float, typer.Option(help="Position-loop bandwidth the driver gains are tuned for [Hz].")]
SubstepsOpt = Annotated[int | None, typer.Option(help="RK4 steps per driver tick (default: automatic).")]
InertialOpt = Annotated[float, typer.Option(help="True robot: relative range of masses, first moments, inertias.")]
AxisOpt = Annotated[float, typer.Option(help="True robot: largest tilt of each body's principal axes, in degrees.")]
FrictionOpt = Annotated[float, typer.Option(help="True robot: relative range of viscous and Coulomb friction.")]
TauExtOpt = Annotated[
    list[str] | None,
    typer.Option("--tau-ext", help="External torque [N·m]: step:JOINT:AMP:T0, pulse:JOINT:AMP:T0:WIDTH, or a CSV "
                 "t,<joint>,... (repeatable, summed; + pushes towards +q)."),
]
# --- payload and true drive gains (kept in one block) ---
PayloadOpt = Annotated[str | None, typer.Option(
    "--payload", help="Attach a known load MASS@LINK[:CX,CY,CZ] (kg, m in the link frame; a 3 cm sphere).")]
TrueGainsOpt = Annotated[float, typer.Option(
    "--true-gains", help="True torque constants drawn ±this fraction off the motors file from the truth seed "
    "(0: the motors file is exact, the default).")]
QuietOpt = Annotated[bool, typer.Option(
    "--quiet", "-q", help="No progress on stderr (the live line on a terminal, the stage line otherwise).")]
DrivesOpt = Annotated[Path | None, typer.Option(
    "--drives", help="drives.yaml: record on CiA 402 drives over CANopen (bus, node ids, encoders; see "
    "docs/stages/record-real.md) instead of the simulated robot.")]
RehearseOpt = Annotated[bool, typer.Option(
    "--rehearse", help="With --drives: run against emulated drives (python-can virtual bus, the simulated robot's "
    "physics and noise): the dry run before touching hardware.")]
InjectOpt = Annotated[list[str] | None, typer.Option(
    "--inject", help="With --rehearse: fault:JOINT@T, heartbeat-loss:JOINT@T or drop-sync:N[@T] (T [s] of "
    "trajectory time; repeatable).")]
CanLogOpt = Annotated[Path | None, typer.Option(
    "--can-log", help="With --drives: also write every CAN frame as a python-can trace (.asc, .blf, .log).")]
RehearseStartOpt = Annotated[str, typer.Option(
    "--rehearse-start", help="With --rehearse: the arm's pose before the run, home (0 rad) or trajectory (its start).")]


def _payload(text: str | None):
    """The --payload load, or None."""
    if text is None:
        return None
    from sysid.model.payload import parse_payload

    return parse_payload(text)


def record(
    robot: RobotArg,
    trajectory: TrajArg,
    output: OutputOpt,
    motors: MotorsOpt = None,
    joints: JointsOpt = None,
    lock: LockOpt = None,
    backend: BackendOpt = "sim",
    rate: RateOpt = 100.0,
    driver_rate: DriverRateOpt = 1000.0,
    seed: SeedOpt = 0,
    truth_seed: TruthSeedOpt = None,
    current_noise: CurrentNoiseOpt = 0.025,
    current_resolution: CurrentResOpt = 0.001,
    encoder_counts: EncoderOpt = 16384,
    current_lag_ms: CurrentLagOpt = 0.0,
    noise_color: NoiseColorOpt = 0.0,
    bandwidth: BandwidthOpt = 5.0,
    substeps: SubstepsOpt = None,
    truth_inertial: InertialOpt = 0.2,
    truth_axis_deg: AxisOpt = 3.0,
    truth_friction: FrictionOpt = 0.3,
    tau_ext: TauExtOpt = None,
    environment: Annotated[Path | None, typer.Option(
        "--environment", help="YAML of environment shapes the links must not touch (see sysid excite).")] = None,
    collision: CollisionOpt = None,
    package_dir: PackageDirOpt = None,
    payload: PayloadOpt = None,
    true_gains: TrueGainsOpt = 0.0,
    quiet: QuietOpt = False,
    drives: DrivesOpt = None,
    rehearse: RehearseOpt = False,
    inject: InjectOpt = None,
    can_log: CanLogOpt = None,
    rehearse_start: RehearseStartOpt = "home",
    json_out: JsonOpt = False,
) -> None:
    """Record a trajectory on the simulated robot into a dataset (τ = N·K·I from the motor current), or with
    --drives on CiA 402 drives over CANopen (--rehearse: emulated drives)."""
    from sysid.acquisition import (
        DEFAULT_TRUTH_SEED,
        PlantConfig,
        SensorModel,
        SimSettings,
        TruthPerturbation,
        parse_tau_ext,
        record_sim,
    )
    from sysid.errors import InputError

    if backend != "sim":
        raise InputError(
            f"--backend {backend!r}: the only recorder backend is 'sim'; logs from a robot go through sysid import"
        )
    from sysid.atomic import check_output, check_outputs

    check_output(output, inputs=(trajectory,), example="run.mcap")
    check_outputs({"-o": output, f"-o {output.name}'s recording": output.with_name(output.name + ".partial")},
                  inputs=(trajectory, Path(robot), motors, environment))
    spec = load_robot_from_cli(robot, motors, joints, lock)
    settings = SimSettings(
        rate=rate, seed=seed, truth_seed=DEFAULT_TRUTH_SEED if truth_seed is None else truth_seed,
        perturbation=TruthPerturbation(truth_inertial, truth_axis_deg, truth_friction),
        plant=PlantConfig(driver_rate=driver_rate, bandwidth_hz=bandwidth, substeps=substeps,
                          sensors=SensorModel(current_noise, current_resolution, encoder_counts,
                                              current_lag_s=current_lag_ms * 1e-3, noise_color=noise_color)),
        payload=_payload(payload), true_gains=true_gains,
    )
    if drives is None and (rehearse or inject or can_log is not None):
        raise InputError("--rehearse, --inject and --can-log need --drives drives.yaml")
    if drives is not None:
        from sysid.progress import command_progress

        where = "emulated drives" if rehearse else f"the drives of {drives.name}"
        with command_progress("record", quiet=quiet or json_out).stage("record", f"run {trajectory.name} on {where}"):
            summary = _record_drives(spec, trajectory, output, drives, settings if rehearse else None, inject, can_log,
                                     rehearse_start)
        _say_drives(summary, json_out)
        return
    external = parse_tau_ext(tau_ext, spec.joints)
    from sysid.progress import command_progress

    tty = sys.stderr.isatty()
    progress = Progress(enabled=not quiet and tty)
    stages = command_progress("record", quiet=quiet or json_out or tty)  # a terminal has the live line instead
    try:
        with stages.stage("record", f"simulate {trajectory.name} into {output.name}"):
            summary = record_sim(spec, trajectory, output, settings, external, progress=progress,
                                 environment=environment, collision=collision, package_dirs=tuple(package_dir or ()))
    except KeyboardInterrupt:
        progress.close()
        partial = output.with_name(output.name + ".partial")
        sys.stderr.write(f"sysid: interrupted; the samples so far are in {partial} (save them with: sysid recover "
                         f"{partial} -o {output})\n" if partial.exists() else "sysid: interrupted; nothing was recorded\n")
        STOP["said"] = True
        raise typer.Exit(stop_code()) from None
    finally:
        progress.close()
    if json_out:
        print_json(summary.as_dict())
    else:
        typer.echo(summary.text())
    if summary.limit_violations:  # a run that left the limits is kept (it is evidence) but never a success
        for line in summary.limit_violations[1:]:
            sys.stderr.write(f"sysid: warning: measured motion outside the limits: {line}\n")
        sys.stderr.write(f"sysid: error: the measured motion left the joint limits ({summary.limit_violations[0]}); "
                         f"{output} is kept for inspection, and sysid fit flags it; lower the external torque or "
                         "payload, or raise --bandwidth\n")
        raise typer.Exit(GOAL_MISSED)


def _record_drives(spec, trajectory: Path, output: Path, drives: Path, settings, inject, can_log, start: str):
    """``record --drives``: the CANopen run (settings: the rehearsal's plant, or None for the bus); its summary."""
    from sysid.acquisition.canopen.inject import parse_injections
    from sysid.errors import InputError
    from sysid.model.drives_yaml import load_drives
    from sysid.model.trajectory import as_trajectory
    from sysid.pipeline.record_drives import RehearsalOptions, record_drives

    if inject and settings is None:
        raise InputError("--inject: faults are injected into emulated drives only; add --rehearse")
    spec_drives = load_drives(drives)
    traj = as_trajectory(trajectory)
    rehearsal = None
    if settings is not None:
        rehearsal = RehearsalOptions(settings, start, parse_injections(inject, spec.joints, traj.duration))
    return record_drives(spec, traj, spec_drives, output, rehearse=rehearsal, can_log=can_log)


def _say_drives(summary, json_out: bool) -> None:
    """Print a drives run's summary; a run the drives stopped is exit 3."""
    if json_out:
        print_json(summary.as_dict())
    else:
        typer.echo(summary.text())
    if summary.stop:
        sys.stderr.write(f"sysid: stopped: {summary.stop}\n")
        raise typer.Exit(GOAL_MISSED)


def recover(
    partial: Annotated[Path, typer.Argument(help="NAME.mcap.partial left by a killed recording (never modified).")],
    output: Annotated[Path | None, typer.Option("-o", "--output", help="Complete dataset to write (default: NAME.mcap "
                                                                       "beside it).")] = None,
    json_out: JsonOpt = False,
) -> None:
    """Save the samples of a killed recording (.partial) as a complete, indexed MCAP dataset."""
    from sysid.dataset import recover as run_recover

    result = run_recover(partial, output)
    for note in result.notes:
        sys.stderr.write(f"sysid: note: {note}\n")
    if json_out:
        print_json(result.as_dict())
    else:
        typer.echo(f"wrote {result.output}: {result.n_samples} samples x {result.n_joints} joints, "
                   f"{result.duration_s:.3f} s recovered from {result.source.name}")


def register(app: typer.Typer) -> None:
    """Add the record and recover commands to the app."""
    app.command("record")(record)
    app.command("recover")(recover)
