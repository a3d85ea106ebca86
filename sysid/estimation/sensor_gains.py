"""Drive gains from a joint-torque sensor: per joint N·K from current against the sensor.

A link-side sensor sees the
torque after the gear; the current also pays the motor-side friction and the rotor's inertia::

    N·K·I = τ_sensor + Ia·q̈ + fv·q̇ + fc·s(q̇) + fo_r

so per joint τ_sensor is fitted on ``[I, −q̈, −q̇, −s(q̇), −1_r]``: N·K with the motor-side
friction separated. Per run r: an offset fo_r (a torque sensor's zero drifts between runs) and,
by default, fv and fc (friction drifts with the actuator's temperature: the Kinova runs span
25–42 °C; shared terms pushed joint 3's N·K from 9.9 to 12.6), Ia shared. A run in which a
joint's sensor reads nothing (peak to peak below :data:`DEAD_SENSOR_NM`) is left out of that
joint's fit (current = friction against a zero sensor would pull N·K toward 0), and a joint
whose sensor is dead in every run is refused, not fitted.

Both signals carry torque the model does not explain (the current: gear ripple, spikes; the
sensor: its own dynamics), so the forward least squares (sensor on current) is pulled low and
the reverse one (current on sensor) high; they are reported as a bracket. With a nominal
model's inverse dynamics τ_m(q, q̇, q̈) (the URDF's, ``model_torque``), N·K is the
instrumental-variable estimate: τ_m correlates with the true joint torque but not with either
signal's errors, so ``β = (ZᵀX)⁻¹Zᵀy`` with Z = X whose current column is τ_m is consistent,
and forward and reverse IV coincide; ``cov = σ² (ZᵀX)⁻¹ ZᵀZ (XᵀZ)⁻¹``. A model off by a factor
(the Kinova URDF is 1.5–3.6 times too light) is still a valid instrument. An N·K more than
:data:`_MAX_RATIO` from the motors file's is refused (a sensor at another scale: Kinova joint 1).
Signals are low-passed (zero phase) first and the fit's covariance uses every
``decimate``-th sample (about two per cut-off period: residuals of filtered signals are
correlated; thinned to the filter's bandwidth they are nearly white).

The result types are :class:`sysid.estimation.drive_gains.DriveGains` and ``JointGain``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from sysid.errors import InputError
from sysid.estimation.drive_gains import DriveGains, JointGain
from sysid.regressor.friction import DEFAULT_COULOMB_EPS, coulomb_shape

__all__ = ["DEAD_SENSOR_NM", "gains_from_sensor"]

#: A torque sensor whose reading spans less than this [N·m] over a run is taken as dead.
DEAD_SENSOR_NM: float = 0.05
#: Ratio of the reverse to the forward regression's N·K above which a note says K is uncertain.
_DISAGREE: float = 1.2
#: Relative std above which an identified gain is reported as not identified.
_MAX_REL_STD: float = 0.2
#: A sensor-method N·K more than this factor off the motors file's is refused (a sensor at another scale).
_MAX_RATIO: float = 2.0
#: A joint whose velocity spans less than this [rad/s] in a run is still there (no friction columns of its own).
_STILL: float = 0.01


def _lowpass(x: np.ndarray, dt: float, cutoff_hz: float) -> np.ndarray:
    from sysid.signals.iir import butter_lowpass_sos, sosfiltfilt

    return sosfiltfilt(butter_lowpass_sos(4, cutoff_hz, 1.0 / dt), x)


def _live_runs(tau_sensor: np.ndarray, bounds: np.ndarray, j: int) -> list[int]:
    """Runs whose sensor on joint j reads something (peak to peak at least :data:`DEAD_SENSOR_NM`)."""
    return [r for r, (lo, hi) in enumerate(zip(bounds[:-1], bounds[1:]))
            if np.ptp(tau_sensor[lo:hi, j]) >= DEAD_SENSOR_NM]


def gains_from_sensor(current: np.ndarray, tau_sensor: np.ndarray, dq: np.ndarray, dt: float,
                      joints: Sequence[str], nominal: np.ndarray | None = None, gear_ratio: np.ndarray | None = None,
                      cutoff_hz: float = 10.0, coulomb_eps: float = DEFAULT_COULOMB_EPS,
                      segments: Sequence[int] | None = None, q: np.ndarray | None = None,
                      model_torque: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray] | None = None,
                      run_names: Sequence[str] | None = None, friction_per_run: bool = True) -> DriveGains:
    """Per-joint N·K from current and a link-side torque sensor (method (i), module docstring).

    Args:
        current: (N, n) motor current [A]; tau_sensor: (N, n) joint torque sensor [N·m];
            dq: (N, n) joint velocity [rad/s]; dt: sample time [s].
        joints: n names. nominal: (n,) the motors file's N·K [N·m/A] or None; gear_ratio: (n,) N.
        cutoff_hz: zero-phase low-pass applied to current, sensor and velocity (q̈ is the
            derivative of the filtered velocity).
        coulomb_eps: velocity scale of the smooth Coulomb shape [rad/s].
        segments: lengths of the consecutive runs stacked in the arrays (each filtered on
            its own); None for one run.
        q: (N, n) joint positions [rad], needed with ``model_torque``.
        model_torque: ``(q, dq, ddq) -> (M, n)`` joint torques [N·m] of a nominal model (the
            URDF's); given, N·K is the instrumental-variable estimate with that torque as the
            instrument of the current (module docstring), else the forward least squares.
        run_names: one name per run, for the notes (default: run indices).
        friction_per_run: viscous and Coulomb terms of each run (friction drifts with the
            actuator's temperature between runs) instead of one pair; ``Ia`` stays shared.

    Raises:
        InputError: mismatched shapes or too few samples.
    """
    current, tau_sensor, dq = (np.asarray(x, dtype=float) for x in (current, tau_sensor, dq))
    n = len(joints)
    if not (current.shape == tau_sensor.shape == dq.shape and current.ndim == 2 and current.shape[1] == n):
        raise InputError(f"drive gains: current, sensor torque and velocity must all be (N, {n}), got "
                         f"{current.shape}, {tau_sensor.shape}, {dq.shape}")
    if model_torque is not None and (q is None or np.shape(q) != current.shape):
        raise InputError(f"drive gains: the model-torque instrument needs the positions q as (N, {n}), "
                         f"got {None if q is None else np.shape(q)}")
    segments = [current.shape[0]] if segments is None else list(segments)
    if sum(segments) != current.shape[0] or min(segments) < 50:
        raise InputError(f"drive gains: segments {segments} must be >= 50 samples each and sum to {current.shape[0]}")
    bounds = np.concatenate([[0], np.cumsum(segments)])
    filt = {k: [] for k in ("i", "t", "v", "a", "m")}
    keep = []
    decimate = max(1, int(round(1.0 / (2.0 * cutoff_hz * dt))))
    edge = int(round(0.1 / dt))  # the filter's start-up at each run's ends
    for lo, hi in zip(bounds[:-1], bounds[1:]):
        v = _lowpass(dq[lo:hi], dt, cutoff_hz)
        a = np.gradient(v, dt, axis=0)
        filt["i"].append(_lowpass(current[lo:hi], dt, cutoff_hz))
        filt["t"].append(_lowpass(tau_sensor[lo:hi], dt, cutoff_hz))
        filt["v"].append(v)
        filt["a"].append(a)
        idx = np.arange(min(edge, (hi - lo) // 4), hi - lo - min(edge, (hi - lo) // 4), decimate)
        if model_torque is not None:
            m = np.zeros((hi - lo, n))
            m[idx] = np.asarray(model_torque(np.asarray(q)[lo:hi][idx], v[idx], a[idx]), dtype=float)
            filt["m"].append(m)
        keep.append(lo + idx)
    rows = np.concatenate(keep)
    f = {k: np.concatenate(v)[rows] for k, v in filt.items() if v}
    run_of = np.concatenate([np.full(len(k), r) for r, k in enumerate(keep)])
    raw_t = tau_sensor[rows]
    out, notes = [], []
    for j, joint in enumerate(joints):
        nom = None if nominal is None else float(nominal[j])
        gear = None if gear_ratio is None else float(gear_ratio[j])
        live = _live_runs(tau_sensor, bounds, j)
        if not live:
            span = float(np.ptp(tau_sensor[:, j]))
            reason = (f"{joint}: torque sensor reads a flat {span:.3g} N·m peak to peak while the current varies by "
                      f"{np.std(current[:, j]):.3g} A (std): dead channel, drive gain not fitted")
            notes.append(reason)
            out.append(JointGain(joint, None, None, nom, gear, refused=reason))
            continue
        if len(live) < len(segments):
            # a run whose sensor is flat on this joint says current = friction, sensor = 0: it
            # would pull N·K toward 0 (Kinova Trajectory1: every sensor flat; 0.50 -> 1.0 on joint 1)
            names = list(run_names) if run_names is not None else [str(r) for r in range(len(segments))]
            notes.append(f"{joint}: runs {[names[r] for r in range(len(segments)) if r not in live]} left out (its "
                         f"sensor reads less than {DEAD_SENSOR_NM} N·m peak to peak there)")
        use = np.isin(run_of, live)
        offsets = (run_of[use][:, None] == np.asarray(live)[None, :]).astype(float)  # one offset per run
        s = coulomb_shape(f["v"][use, j], coulomb_eps)
        if friction_per_run:  # fv, fc of each run the joint moves in (temperature); Ia shared
            moving = offsets[:, [k for k, r in enumerate(live) if np.ptp(dq[bounds[r]:bounds[r + 1], j]) > _STILL]]
            terms = [-f["a"][use, j], *(-f["v"][use, j][:, None] * moving).T, *(-s[:, None] * moving).T]
        else:
            terms = [-f["a"][use, j], -f["v"][use, j], -s]
        nuisance = np.column_stack([*terms, -offsets])
        n_fr = len(terms)
        x = np.column_stack([f["i"][use, j], nuisance])
        y = f["t"][use, j]
        if model_torque is None:
            coef, *_ = np.linalg.lstsq(x, y, rcond=None)
            bread = np.linalg.pinv(x.T @ x)
            res = y - x @ coef
            cov_unit = bread
        else:  # just-identified IV: the model torque stands in for the current as its instrument
            z = np.column_stack([f["m"][use, j], nuisance])
            zx = z.T @ x
            coef = np.linalg.solve(zx, z.T @ y)
            res = y - x @ coef
            zx_inv = np.linalg.inv(zx)
            cov_unit = zx_inv @ (z.T @ z) @ zx_inv.T
        dof = max(len(y) - x.shape[1], 1)
        sigma2 = float(res @ res) / dof
        std = np.sqrt(np.maximum(np.diag(sigma2 * cov_unit), 0.0))
        rmse = float(np.sqrt(np.mean((raw_t[use, j] - x @ coef) ** 2)))
        r_n = (n_fr - 1) // 2
        if friction_per_run:
            friction = {"Ia": float(coef[1]), "Ia_std": float(std[1]),
                        "fv_per_run": coef[2:2 + r_n].tolist(), "fv_std_per_run": std[2:2 + r_n].tolist(),
                        "fc_per_run": coef[2 + r_n:2 + 2 * r_n].tolist(),
                        "fc_std_per_run": std[2 + r_n:2 + 2 * r_n].tolist()}
        else:
            names = ("Ia", "fv", "fc")
            friction = {**{k: float(c) for k, c in zip(names, coef[1:4])},
                        **{f"{k}_std": float(s_) for k, s_ in zip(names, std[1:4])}}
        friction.update(fo_per_run=coef[1 + n_fr:].tolist(), runs=live)
        if nom and coef[0] > 0 and not (1.0 / _MAX_RATIO < coef[0] / nom < _MAX_RATIO):
            reason = (f"{joint}: the sensor gives N·K {coef[0]:.3g} ± {std[0]:.2g} N·m/A, {coef[0] / nom:.2f} times "
                      f"the motors file's {nom:.3g}: the sensor does not read this joint's torque at the current's "
                      "scale (check its calibration); drive gain not fitted")
            notes.append(reason)
            out.append(JointGain(joint, None, None, nom, gear, friction, rmse, reason))
            continue
        if not (coef[0] > 0 and std[0] < _MAX_REL_STD * coef[0]):
            reason = (f"{joint}: current does not explain the sensor torque (N·K {coef[0]:.3g} ± {std[0]:.2g} N·m/A); "
                      "excite the joint more or check the sensor's sign")
            notes.append(reason)
            out.append(JointGain(joint, None, None, nom, gear, friction, rmse, reason))
            continue
        rev = np.linalg.lstsq(np.column_stack([y, -nuisance]), x[:, 0], rcond=None)[0][0]
        reverse = float(1.0 / rev) if rev > 0 else None
        fwd = float(np.linalg.lstsq(x, y, rcond=None)[0][0])
        if model_torque is None and (reverse is None or reverse > _DISAGREE * coef[0]):
            notes.append(f"{joint}: forward and reverse regressions give N·K {coef[0]:.3g} and "
                         f"{'-' if reverse is None else f'{reverse:.3g}'} N·m/A: current and sensor both carry torque "
                         "the model does not explain; K lies between, the std describe neither")
        out.append(JointGain(joint, float(coef[0]), float(std[0]), nom, gear, friction, rmse, reverse=reverse,
                             forward=fwd))
    return DriveGains("sensor", tuple(out), int(len(f["i"])), tuple(notes))
