"""One control tick of the interaction runtime: measure → observe → admit → command.

At every period (the paper's 10 ms) the loop reads the drivers' latest measurement (encoder
angle, velocity, current, and the current averaged over the period as position drivers report
it), turns current into motor torque (eq. 6), estimates the external
torque with the momentum observer, advances the variable admittance and hands the modified
trajectory θ_m to the position drivers for the next period, interpolated linearly over the
period with θ̇_m as velocity feed-forward (the drivers' interpolated position mode). All blocks run in the same tick,
in that order, on that tick's data: the command computed at tick k acts from tick k on. Seed
001 lost a whole sample to block communication (§3.1, Fig. 3.3); a test pins that this loop
does not.

The plant is the simulated robot of :mod:`sysid.acquisition` with its TRUE parameters; the
person (:mod:`sysid.runtime.human`) acts on the true state at the drivers' rate.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from sysid.errors import InputError
from sysid.model.drives import torque_from_current
from sysid.runtime.admittance import VariableAdmittance
from sysid.runtime.observer import MomentumObserver

__all__ = ["InteractionLog", "run_interaction"]


@dataclass(frozen=True)
class InteractionLog:
    """What an interaction run recorded, one row per control period.

    Attributes:
        t: (K,) times [s].
        q: (K, n) measured positions [rad]; dq: (K, n) measured velocities [rad/s].
        current: (K, n) measured currents [A]; tau_motor: (K, n) N·K·I [N·m].
        tau_ext_true: (K, n) the person's torque at the tick [N·m]; tau_ext_est: (K, n) τ̂_ext [N·m].
        q_cmd: (K, n) commanded positions sent to the drivers [rad]; dq_cmd: (K, n) [rad/s].
        theta_d: (K, m) admittance reference θ_d [rad] of the admitted joints.
        alpha: (K, m) switching coefficient of eq. 20; damping: (K, m) B_v [N·m·s/rad].
        admitted: (m,) indices of the admitted joints.
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    current: np.ndarray
    tau_motor: np.ndarray
    tau_ext_true: np.ndarray
    tau_ext_est: np.ndarray
    q_cmd: np.ndarray
    dq_cmd: np.ndarray
    theta_d: np.ndarray
    alpha: np.ndarray
    damping: np.ndarray
    admitted: tuple[int, ...]


def run_interaction(
    plant,
    observer: MomentumObserver,
    admittance: VariableAdmittance,
    admitted: tuple[int, ...],
    q_hold: np.ndarray,
    person: Callable[[float, np.ndarray, np.ndarray], np.ndarray],
    duration: float,
    period: float = 0.01,
    plan: Callable[[float], tuple[np.ndarray, np.ndarray, np.ndarray]] | None = None,
) -> InteractionLog:
    """Run the closed loop.

    Args:
        plant: a :class:`sysid.acquisition.SimulatedRobot`, already reset at its start pose.
        observer: the momentum observer (its period must equal ``period``).
        admittance: the variable admittance of the admitted joints (period ``period``).
        admitted: (m,) indices of the joints the admittance moves.
        q_hold: (n,) positions [rad] the other joints hold.
        person: (t, q_true, dq_true) -> τ_ext (n,) [N·m], evaluated at the drivers' rate.
        duration: run time [s].
        period: control period [s] (a whole number of driver ticks).
        plan: t -> (θ_0, θ̇_0, θ̈_0) of the admitted joints, a planned motion the admittance
            modifies (None: the admittance's fixed θ_0).
    """
    ticks = period / plant.dt
    if abs(ticks - round(ticks)) > 1e-9 or round(ticks) < 1:
        raise InputError(f"control period {period} s is not a whole number of driver ticks of {plant.dt} s")
    if abs(observer.dt - period) > 1e-12 or abs(admittance.dt - period) > 1e-12:
        raise InputError("observer, admittance and loop must share one period")
    ticks = int(round(ticks))
    steps = int(round(duration / period))
    n = plant.n
    idx = list(admitted)
    q_cmd = np.array(q_hold, dtype=float)
    q_cmd[idx] = admittance.theta_m
    dq_cmd = np.zeros(n)
    ddq_cmd = np.zeros(n)
    keys = ("t", "q", "dq", "current", "tau_motor", "tau_ext_true", "tau_ext_est", "q_cmd", "dq_cmd", "theta_d",
            "alpha", "damping")
    rows: dict[str, list[np.ndarray]] = {k: [] for k in keys}

    def driver_tick(q_ref: np.ndarray) -> object:
        q_true, dq_true = plant.state
        return plant.step(q_ref, dq_cmd, ddq_cmd, person(plant.time, q_true, dq_true))

    reading = driver_tick(q_cmd)  # the drivers' first report
    mean_current = reading.current  # unused by the observer's first step
    for k in range(steps):
        # the runtime's tick: all blocks on the latest report, no sample lost between them
        tau_motor = torque_from_current(reading.current, plant.torque_per_amp)
        tau_hat = observer.step(reading.q, reading.dq, tau_motor, torque_from_current(mean_current, plant.torque_per_amp))
        theta0 = dtheta0 = ddtheta0 = None
        if plan is not None:
            theta0, dtheta0, ddtheta0 = plan(reading.t + period)
        theta, dtheta, ddtheta = admittance.step(tau_hat[idx], theta0, dtheta0, ddtheta0)
        q_start = q_cmd
        q_cmd = q_cmd.copy()
        dq_cmd = np.zeros(n)
        ddq_cmd = np.zeros(n)
        q_cmd[idx], dq_cmd[idx], ddq_cmd[idx] = theta, dtheta, ddtheta
        values = (np.array(reading.t), reading.q, reading.dq, reading.current, tau_motor, plant.last.tau_ext, tau_hat,
                  q_cmd, dq_cmd, admittance.last["theta_d"], admittance.last["alpha"], admittance.last["B"])
        for key, value in zip(keys, values):
            rows[key].append(np.array(value, dtype=float))
        # the drivers run the new command from their very next tick, interpolated over the period
        # (the mean current covers the ticks whose torque acted between two observer samples:
        # this tick's reading up to, not including, the next one)
        currents = reading.current.copy()
        for i in range(ticks):
            reading = driver_tick(q_start + (q_cmd - q_start) * ((i + 1) / ticks))
            if i < ticks - 1:
                currents += reading.current
        mean_current = currents / ticks
    arrays = {k: np.array(v) for k, v in rows.items()}
    return InteractionLog(admitted=tuple(idx), **arrays)
