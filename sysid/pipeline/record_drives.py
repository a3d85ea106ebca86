"""``sysid record ROBOT traj.csv --drives drives.yaml [--rehearse]``: a trajectory run on CiA 402 drives.

The sequence (nothing moves that was not checked):

1. the trajectory's envelope (:func:`~sysid.pipeline.drive_envelope.check_envelope`) and
   the output path, before the bus is opened;
2. every drive over SDO (:func:`~sysid.acquisition.canopen.master.configure`): identity,
   modes, PDO mapping, limits, measured pose; the ramp from that pose to the trajectory's
   start is planned and checked;
3. NMT start, then the cycle on SYNC: shutdown → switch on → enable operation, the ramp,
   the trajectory, a short hold at its end; disable voltage; NMT pre-operational.

Each period the master waits for its deadline, sends SYNC, takes the drives' TPDOs, checks
them (:class:`~sysid.pipeline.drive_session.Monitor`) and sends every drive its controlword
and the target two periods ahead (the drives interpolate with one period of delay). A stop
(fault bit, EMCY, lost heartbeat, following error, current beyond its limit, a run of missed
SYNC deadlines, a silent drive, Ctrl-C) sends every drive a quick stop in the same period,
keeps cycling until they are at rest, disables them and ends: the recording is kept, the
summary says why, the command exits 3.

Every frame goes to the dataset's ``/can/frames`` topic and every kept period (see
:mod:`sysid.acquisition.canopen.decode`) to its JointState topics, through the crash-safe
:class:`~sysid.dataset.DatasetWriter`; ``can_log`` also writes the frames as a python-can
trace (``.asc``, ``.blf``, ``.log``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from sysid.acquisition.canopen import cia402 as c
from sysid.acquisition.canopen.cia402 import JointScale
from sysid.acquisition.canopen.decode import CycleDecoder
from sysid.acquisition.canopen.emulator import EmulatedDrives
from sysid.acquisition.canopen.inject import Injection
from sysid.acquisition.canopen.link import open_link
from sysid.acquisition.canopen.master import DriveLimits, Master, configure
from sysid.acquisition.canopen.node import load_eds
from sysid.acquisition.simulate import SimSettings, make_plant
from sysid.dataset import DatasetWriter
from sysid.dataset.can_frames import CAN_FRAME, CAN_FRAME_MSGDEF, CAN_TOPIC, encode_can_frames
from sysid.errors import InputError
from sysid.model.drives import torque_from_current
from sysid.model.drives_yaml import DrivesSpec
from sysid.model.robot import RobotSpec
from sysid.model.trajectory import Trajectory, TrajectoryLike, as_trajectory
from sysid.model.trajectory_csv import match_robot
from sysid.pipeline.drive_envelope import Ramp, check_envelope, plan_ramp
from sysid.pipeline.drive_summary import DriveRecordSummary, drive_metadata
from sysid.pipeline.drive_session import Monitor, TraceWriter

__all__ = ["RehearsalOptions", "DriveRecordSummary", "record_drives"]

_ENABLE_STEPS = ((c.CW_SHUTDOWN, "ready to switch on"), (c.CW_SWITCH_ON, "switched on"),
                 (c.CW_ENABLE, "operation enabled"))
_STEP_CYCLES = 50  # periods a drive gets to reach each state of the enable sequence
_HOLD_END = 0.25  # [s] at the trajectory's last pose before disabling
_STOP_WINDOW = 2.0  # [s] longest wait for the drives to come to rest after a quick stop


@dataclass(frozen=True)
class RehearsalOptions:
    """The emulated drives of ``--rehearse``.

    Attributes:
        sim: the simulated plant (seeds, truth, sensors; its log rate is the SYNC rate).
        start: the arm's pose before the run: ``home`` (0 rad, or the middle of a range
            without 0), ``trajectory`` (the trajectory's start: no ramp), or an (n,) pose [rad].
        injections: faults to inject.
    """

    sim: SimSettings = field(default_factory=SimSettings)
    start: str | tuple[float, ...] = "home"
    injections: tuple[Injection, ...] = ()

    def __post_init__(self) -> None:
        if isinstance(self.start, str) and self.start not in ("home", "trajectory"):
            raise InputError(f"--rehearse-start {self.start!r}: expected home or trajectory")


def _limits(robot: RobotSpec) -> DriveLimits:
    lim = robot.limit_arrays()
    return DriveLimits(lim["lower"], lim["upper"], lim["velocity"], lim["acceleration"])


def _home(robot: RobotSpec) -> np.ndarray:
    lim = robot.limit_arrays()
    zero_inside = (lim["lower"] <= 0.0) & (lim["upper"] >= 0.0)
    middle = np.where(np.isfinite(lim["lower"] + lim["upper"]), 0.5 * (lim["lower"] + lim["upper"]), 0.0)
    return np.where(zero_inside, 0.0, middle)


def _emulate(link, robot: RobotSpec, trajectory: Trajectory, drives: DrivesSpec, scale: JointScale,
             options: RehearsalOptions):
    """The emulated drives of a rehearsal, attached to the link; returns (drives, plant, settings)."""
    counts = {d.counts_per_rev for d in drives.drives}
    sensors = options.sim.plant.sensors
    if len(counts) == 1:
        sensors = replace(sensors, encoder_counts=counts.pop())
    rate = 1.0 / drives.sync_period
    settings = replace(options.sim, rate=rate, plant=replace(options.sim.plant, sensors=sensors))
    plant = make_plant(robot, settings)
    if isinstance(options.start, str):
        start = trajectory.q[0].copy() if options.start == "trajectory" else _home(robot)
    else:
        start = np.asarray(options.start, dtype=float)
        if start.shape != (robot.dof,):
            raise InputError(f"rehearsal start pose: expected {robot.dof} angles, got {start.shape}")
    emulated = EmulatedDrives(plant, drives, scale, start, options.injections)
    emulated.attach(link.drive_network)
    link.drives = emulated
    return emulated, plant, settings


class _Plan:
    """Targets over bus time once every drive is enabled: ramp, trajectory, hold."""

    def __init__(self, ramp: Ramp, trajectory: Trajectory, t_motion: float) -> None:
        self.ramp = ramp
        self.trajectory = trajectory
        self.t_zero = t_motion + ramp.duration  # bus time of trajectory time 0
        self.t_end = self.t_zero + trajectory.duration
        self.t0 = float(trajectory.t[0])

    def state(self, t_bus: float) -> tuple[np.ndarray, np.ndarray]:
        """(q [rad], dq [rad/s]) (n,) at bus time t_bus."""
        if t_bus < self.t_zero:
            return self.ramp.sample(t_bus - (self.t_zero - self.ramp.duration))
        s = t_bus - self.t_zero
        if s >= self.trajectory.duration:
            return self.trajectory.q[-1].copy(), np.zeros(self.trajectory.q.shape[1])
        q, dq, _ = self.trajectory.sample(np.array([self.t0 + s]))
        return q[0], dq[0]


def record_drives(
    robot: RobotSpec,
    trajectory: TrajectoryLike,
    drives: DrivesSpec,
    output: str | Path,
    *,
    rehearse: RehearsalOptions | None = None,
    can_log: str | Path | None = None,
) -> DriveRecordSummary:
    """Run a trajectory on CiA 402 drives (or emulated ones) and record it.

    Args:
        robot: the robot; its identified joints are recorded.
        trajectory: the reference (any joint order; matched to the robot).
        drives: the drives file (every recorded joint needs a drive).
        output: the ``.mcap`` dataset to write.
        rehearse: emulated drives on the virtual interface; None for the drives file's bus.
        can_log: a python-can trace to write as well (``.asc``, ``.blf``, ``.log``), or None.

    Returns:
        The summary; ``stop`` says why a run ended early (the CLI exits 3).

    Raises:
        LimitViolationError: the trajectory or the ramp is beyond a limit (no drive enabled).
        InputError: a bad drives file, output, bus, or a drive that does not answer or lacks the mode.
    """
    from sysid.atomic import check_output

    output = Path(output)
    trajectory = match_robot(as_trajectory(trajectory), robot)
    drives = drives.for_joints(robot.joints)
    if any(d.mode != "csp" for d in drives.drives):
        raise InputError(f"{drives.source or 'drives'}: mode cst is mapped and checked, but recording runs in csp "
                         "only; set mode: csp")
    check_output(output, inputs=tuple(p for p in (trajectory.source,) if p), example="run.mcap")
    envelope = check_envelope(robot, trajectory, drives)
    scale = JointScale.of(drives.drives, robot.motors)
    link = open_link(drives.bus, rehearse is not None)
    trace = session = None
    start_wall = time.perf_counter()
    try:
        trace = TraceWriter.open(can_log) if can_log is not None else None
        plant = settings = None
        if rehearse is not None:
            emulated, plant, settings = _emulate(link, robot, trajectory, drives, scale, rehearse)
        nodes = configure(link.network, drives, scale, _limits(robot), load_eds())
        measured = np.array([n.position for n in nodes])
        ramp = plan_ramp(robot, measured, trajectory.q[0])
        meta = drive_metadata(robot, trajectory, drives, nodes, plant, settings, envelope, ramp)
        session = _Session(link, robot, trajectory, drives, scale, ramp, measured, rehearse, trace)
        writer = DatasetWriter(output, robot.joints, meta)
        try:
            session.run(writer)
        except BaseException:
            writer.close(keep_partial=True)  # a crash-safe recording keeps its .partial
            raise
        if session.samples == 0 and not session.stop:
            session.stop = "no period had every drive answering and powered"
        output = writer.close(keep_partial=session.samples == 0)  # frames only: kept as NAME.partial
    except Exception:
        if session is not None:  # whatever failed, no drive stays enabled
            session.master.command(c.CW_QUICK_STOP, session.targets, np.zeros_like(session.targets), True)
            session.master.command(c.CW_DISABLE_VOLTAGE, session.targets, np.zeros_like(session.targets), True)
        raise
    finally:
        if trace is not None:
            trace.write(link.log.take())  # frames of a set-up that failed before the cycle
            trace.close()
        link.close()
    return DriveRecordSummary(
        path=output, joints=tuple(robot.joints), rehearsal=rehearse is not None, n_samples=session.samples,
        periods=session.cycle, duration=session.duration, wall_time=time.perf_counter() - start_wall,
        bus_time=link.clock.t, stop=session.stop, stop_time=session.stop_time, missed_sync=session.missed_total,
        nodes=tuple(nodes), envelope=envelope, frames=session.frames,
        can_log=None if can_log is None else Path(can_log), trajectory_start=session.trajectory_start)


class _Session:
    """The cycle on SYNC of one run (see the module docstring)."""

    def __init__(self, link, robot, trajectory, drives, scale, ramp, measured, rehearse, trace) -> None:
        self.link, self.robot, self.trajectory, self.drives, self.scale = link, robot, trajectory, drives, scale
        self.ramp, self.measured, self.trace = ramp, measured, trace
        self.master = Master(link.network, drives)
        self.monitor = Monitor(link.network, drives, scale, np.array([m.current_limit for m in robot.motors]))
        self.monitor.on_emcy = self._emcy
        self.decoder = CycleDecoder(drives, scale)
        self.injections = rehearse.injections if rehearse is not None else ()
        self.emulated = link.drives if rehearse is not None else None
        self.torque_per_amp = robot.torque_per_amp()
        self.period = drives.sync_period
        self.cycle = 0
        self.samples = 0
        self.frames = 0
        self.missed_total = 0
        self.stop = ""
        self.stop_time = math.nan
        self.duration = 0.0
        self.plan: _Plan | None = None
        self.trajectory_start = math.nan
        self.targets = scale.counts(measured)
        self.velocities = np.zeros(len(measured), dtype=np.int64)

    # ------------------------------------------------------------------ output
    def _drain(self, writer: DatasetWriter, handle: int) -> None:
        frames = self.link.log.take()
        if not len(frames):
            return
        self.frames += len(frames)
        if self.decoder.t_origin is None:
            self.decoder.t_origin = float(frames.t[0])
        if self.trace is not None:
            self.trace.write(frames)
        writer.append_messages(handle, frames.t - self.decoder.t_origin, encode_can_frames(frames))
        self._write(writer, self.decoder.feed(frames))

    def _write(self, writer: DatasetWriter, s) -> None:
        if len(s):
            tau = torque_from_current(s.current, self.torque_per_amp)
            writer.append(s.t, s.q, s.dq, s.current, tau, q_ref=s.q_ref, dq_ref=s.dq_ref)
            self.samples += len(s)

    # ------------------------------------------------------------------ the cycle
    def _dropped(self, t_traj: float) -> bool:
        """A rehearsal's injected SYNC drop covers this period."""
        for inj in self.injections:
            if inj.kind == "drop-sync" and inj.time <= t_traj + 1e-12 < inj.time + inj.count * self.period:
                return True
        return False

    def _t_traj(self, t_bus: float) -> float:
        return t_bus - self.plan.t_zero if self.plan is not None else -math.inf

    def run(self, writer: DatasetWriter) -> None:
        """Enable, move, stop or finish, disable: every period until the drives are disabled."""
        self.handle = writer.add_topic(CAN_TOPIC, CAN_FRAME, CAN_FRAME_MSGDEF)
        link = self.link
        link.auto_pump = False  # the cycle pumps at its waits (a rehearsal's frames move in bulk)
        self.master.nmt(0x01)
        self.t_first = link.align(link.now() + self.period)
        self.monitor.started(link.now())
        self.phase, self.step, self.waited, self.missed_run, self.stop_cycles = "enable", 0, 0, 0, 0
        self.next_heartbeat, self.synced = 0.0, -1
        running = True
        while running:
            try:
                running = self._period(writer)
            except KeyboardInterrupt:  # Ctrl-C anywhere in a period: quick stop from the next one
                self._halt("interrupted (Ctrl-C)", self.t_first + self.cycle * self.period)
                if self.synced == self.cycle:  # this period's SYNC went out: never send its number twice
                    self.cycle += 1
        self.master.command(c.CW_DISABLE_VOLTAGE, self.targets, np.zeros_like(self.targets))
        self.master.nmt(0x80)
        link.wait_replies(lambda: True, 0.0)
        self._drain(writer, self.handle)
        self._write(writer, self.decoder.finish())
        if self.plan is not None and self.decoder.t_origin is not None:
            self.trajectory_start = self.plan.t_zero - self.decoder.t_origin
        if self.plan is not None:
            end = self.stop_time if self.stop else self.trajectory.duration
            self.duration = max(0.0, min(end, self.trajectory.duration))

    def _emcy(self) -> None:
        """An EMCY arrived: quick stop every drive now (from the receiving thread on hardware); the next
        period's checks give the reason."""
        if getattr(self, "handle", None) is not None and self.phase in ("motion", "enable"):
            self.master.command(c.CW_QUICK_STOP, self.targets, np.zeros_like(self.targets))

    def _halt(self, reason: str, deadline: float) -> None:
        """Stop for ``reason`` (the first one counts): quick stop from this period on."""
        if not self.stop:
            self.stop = reason
            self.stop_time = self._t_traj(deadline)
        if self.phase not in ("stopping", "disable"):
            self.phase = "stopping"

    def _period(self, writer: DatasetWriter) -> bool:
        """One SYNC period; False once the drives are disabled."""
        link, master = self.link, self.master
        deadline = self.t_first + self.cycle * self.period
        link.log.cycle = self.cycle
        late = link.wait_until(deadline)
        if self._dropped(self._t_traj(deadline)):
            self.missed_run += 1
            self.missed_total += 1
            self.cycle += 1
            return True
        skipped = int(late // self.period)
        if skipped:  # the master woke past later deadlines: they are missed
            self.missed_run += skipped
            self.missed_total += skipped
            self.cycle += skipped
            deadline = self.t_first + self.cycle * self.period
            link.log.cycle = self.cycle
        self.monitor.begin_cycle()
        master.sync(self.cycle)
        self.synced = self.cycle
        link.wait_replies(self.monitor.complete, 0.6 * self.period)
        reason = self.monitor.check(deadline, self.phase == "motion")
        if self.missed_run >= self.drives.max_missed_sync:
            reason = "; ".join(r for r in (f"missed {self.missed_run} SYNC deadlines in a row (limit "
                                           f"{self.drives.max_missed_sync})", reason) if r)
        self.missed_run = 0
        if reason:
            self._halt(reason, deadline)
        refresh = deadline >= self.next_heartbeat
        if refresh:
            master.heartbeat()
            self.next_heartbeat = deadline + self.drives.heartbeat_producer
        cw, done = self._command(self.phase, self.step, deadline)
        going = self._advance_phase(deadline, done)
        master.command(cw, self.targets, self.velocities, refresh)
        self._drain(writer, self.handle)
        self.cycle += 1
        return going

    def _advance_phase(self, deadline: float, done: bool) -> bool:
        """The next phase after this period's checks; False once disabling is done."""
        if self.phase == "enable":
            want = _ENABLE_STEPS[self.step][1]
            if self.monitor.all_in(want):
                self.step, self.waited = self.step + 1, 0
                if self.step == len(_ENABLE_STEPS):
                    self.phase, self.plan = "motion", _Plan(self.ramp, self.trajectory, deadline)
                    if self.emulated is not None:
                        self.emulated.t_zero = self.plan.t_zero
            else:
                self.waited += 1
                if self.waited > _STEP_CYCLES:
                    self._halt(f"drives did not reach '{want}': {self.monitor.states()}", deadline)
        elif self.phase == "stopping":
            self.stop_cycles += 1
            if self.monitor.at_rest() or self.stop_cycles * self.period > _STOP_WINDOW:
                self.phase = "disable"
        elif self.phase == "disable":
            return False
        elif done:
            self.phase = "disable"
        return True

    def _command(self, phase: str, step: int, deadline: float) -> tuple[int, bool]:
        """(controlword, trajectory finished) for this period; updates the targets."""
        self.velocities = np.zeros(len(self.targets), dtype=np.int64)
        if phase == "enable":
            return _ENABLE_STEPS[step][0], False
        if phase == "stopping":
            return c.CW_QUICK_STOP, False
        if phase == "disable":
            return c.CW_DISABLE_VOLTAGE, False
        ahead = deadline + 2 * self.period  # the drives reach a target two periods after it is sent
        q, dq = self.plan.state(ahead)
        self.targets, self.velocities = self.scale.counts(q), self.scale.velocity(dq)
        return c.CW_ENABLE, deadline >= self.plan.t_end + _HOLD_END
