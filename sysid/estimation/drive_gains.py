"""Drive-gain identification: the torque per ampere N·K of each joint, two ways.

sysid turns current into torque with ``τ = N·K·I`` (eq. 6) and the motors file's K; data
sheets are off by 10–20 %. Two identifications from the literature:

**(i) From a joint-torque sensor** (:func:`gains_from_sensor`). A link-side sensor sees the
torque after the gear; the current also pays the motor-side friction and the rotor's inertia::

    N·K·I = τ_sensor + Ia·q̈ + fv·q̇ + fc·s(q̇) + fo_r

so per joint the linear fit of τ_sensor on ``[I, −q̈, −q̇, −s(q̇), −1_r]`` gives N·K with the
motor-side friction separated; the offset fo_r is one per run r (a torque sensor's zero
drifts between runs, and so does friction with temperature). The reverse regression (current
on the sensor torque and the same terms) is reported beside it: what either signal carries
beyond the model pulls its own fit's N·K low (attenuation), so the two bracket K. Signals are low-passed (zero phase) first and the fit's
covariance uses every ``decimate``-th sample (about two per cut-off period: residuals of
filtered signals are correlated; thinned to the filter's bandwidth they are nearly white). A
sensor that reports nothing (peak to peak below :data:`DEAD_SENSOR_NM`) is refused, not fitted.

**(ii) Global identification with a known payload** (:func:`global_gains`; Gautier & Briot,
"Global identification of joint drive gains and dynamic parameters of robots", 2014). With the
logged torque ``τ = N·K·I`` (motors-file K) and the true gain ``g_j = K_true / K``, every
joint row of every run says ``Y_j φ − g_j τ_j = −Y_j S φ_L``, with φ_L the known load (zero on
the run without it). Without the load the system is homogeneous (φ and g scale together);
the load's known mass fixes the scale. The stacked linear least squares in θ = [φ, g] has the
measured τ in a *column*, and its noise biases g toward 0 (errors in variables: measured 5 %
on vsa_torso's weakly loaded joints, 0.1 % without current noise). So it only starts a
Gauss–Newton fit of the model with the noise where it is, ``τ_j = h_j Y_j (φ + φ_L)``,
``h_j = 1/g_j`` (all from the runs' normal-equation sums); ``cov(h) = σ² (JᵀJ)⁺`` and
``std(g) = std(h)/h²``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from sysid.errors import InputError
from sysid.regressor.friction import DEFAULT_COULOMB_EPS, coulomb_shape
from sysid.regressor.normal_equations import NormalEquations

__all__ = ["DEAD_SENSOR_NM", "JointGain", "DriveGains", "gains_from_sensor", "global_gains", "motors_yaml_text"]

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


@dataclass(frozen=True)
class JointGain:
    """One joint's identified drive gain.

    Attributes:
        joint: name.
        torque_per_amp: identified N·K [N·m/A] (None when refused).
        std: its standard deviation [N·m/A].
        nominal: the motors file's N·K [N·m/A] (None when unknown).
        gear_ratio: N (None when unknown); torque_constant: identified K = N·K / N [N·m/A].
        friction: motor-side terms (sensor method): ``Ia, fv, fc, fo`` with ``*_std``.
        rmse: residual RMSE [N·m] of the fit on this joint.
        refused: why the joint was not fitted (None when fitted).
        reverse: (sensor method) N·K of the reverse regression, current on the sensor torque
            [N·m/A]: the forward fit is pulled low by what the current carries beyond the model,
            the reverse one high by what the sensor does; far apart, K lies between them.
        forward: (sensor method) N·K of the forward regression, sensor torque on the current.
    """

    joint: str
    torque_per_amp: float | None
    std: float | None
    nominal: float | None = None
    gear_ratio: float | None = None
    friction: dict | None = None
    rmse: float | None = None
    refused: str | None = None
    reverse: float | None = None
    forward: float | None = None

    @property
    def torque_constant(self) -> float | None:
        """K [N·m/A] when N is known."""
        if self.torque_per_amp is None or not self.gear_ratio:
            return None
        return self.torque_per_amp / self.gear_ratio

    def to_dict(self) -> dict:
        """JSON-friendly form (the motors section's ``identified`` entry)."""
        k_std = None if self.std is None or not self.gear_ratio else self.std / self.gear_ratio
        return {"torque_per_amp": self.torque_per_amp, "torque_per_amp_std": self.std,
                "torque_constant": self.torque_constant, "torque_constant_std": k_std,
                "nominal_torque_per_amp": self.nominal, "ratio_to_nominal":
                    None if self.torque_per_amp is None or not self.nominal else self.torque_per_amp / self.nominal,
                "friction_motor_side": self.friction, "rmse_Nm": self.rmse, "refused": self.refused,
                "torque_per_amp_reverse_regression": self.reverse,
                "torque_per_amp_forward_regression": self.forward}


@dataclass(frozen=True)
class DriveGains:
    """Identified drive gains of a robot's joints.

    Attributes:
        method: ``"sensor"`` or ``"global"``.
        joints: per joint, its :class:`JointGain`.
        n_samples: samples used (all runs).
        notes: human-readable lines (refusals, conditioning).
    """

    method: str
    joints: tuple[JointGain, ...]
    n_samples: int
    notes: tuple[str, ...] = ()

    def gain(self, joint: str) -> JointGain:
        """The entry of one joint."""
        for g in self.joints:
            if g.joint == joint:
                return g
        raise InputError(f"drive gains: no joint {joint!r}; the joints are {[g.joint for g in self.joints]}")

    def to_dict(self) -> dict:
        """JSON-friendly form: method, notes, per joint entries."""
        return {"method": self.method, "n_samples": self.n_samples, "notes": list(self.notes),
                "joints": {g.joint: g.to_dict() for g in self.joints}}


def _lowpass(x: np.ndarray, dt: float, cutoff_hz: float) -> np.ndarray:
    from scipy.signal import butter, sosfiltfilt

    sos = butter(4, cutoff_hz, fs=1.0 / dt, output="sos")
    return sosfiltfilt(sos, x, axis=0)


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


def _augmented(ne: NormalEquations, load: np.ndarray | None, raw: bool) -> tuple[np.ndarray, np.ndarray, float]:
    """Gram G (p+n, p+n), linear term h and constant c of Σ_j ||Y_j φ − g_j τ_j + Y_j φ_L||²."""
    a, b, c = (ne.yty_raw, ne.ytt_raw, ne.ttt_raw) if raw else (ne.yty, ne.ytt, ne.ttt)
    n, p = len(ne.joints), len(ne.names)
    g = np.zeros((p + n, p + n))
    h = np.zeros(p + n)
    const = 0.0
    for j in range(n):
        g[:p, :p] += a[j]
        g[:p, p + j] -= b[j]
        g[p + j, :p] -= b[j]
        g[p + j, p + j] += c[j]
        if load is not None:
            al = a[j] @ load
            h[:p] += al
            h[p + j] -= b[j] @ load
            const += float(load @ al)
    return g, h, const


def _gauss_newton(runs, loads, phi, g, n: int, p: int, iterations: int = 30):
    """Maximum likelihood with the noise where it is, in the measured torque::

        τ_j = h_j · Y_j (φ + φ_L),   h_j = 1 / g_j

    solved by Gauss–Newton from the linear solution; returns φ, h, JᵀJ (p+n square, filtered
    sums), the residual sum of squares on the raw sums, and the rank used.
    """
    h = 1.0 / np.where(np.abs(g) > 1e-6, g, 1.0)
    rank = p + n
    for _ in range(iterations):
        jtj = np.zeros((p + n, p + n))
        jtr = np.zeros(p + n)
        for ne, load in zip(runs, loads):
            for j in range(n):
                a, b = ne.yty[j], ne.ytt[j]
                phi_l = phi if load is None else phi + load
                a_phi = a @ phi_l
                jtj[:p, :p] += h[j] ** 2 * a
                jtj[:p, p + j] += h[j] * a_phi
                jtj[p + j, :p] += h[j] * a_phi
                jtj[p + j, p + j] += phi_l @ a_phi
                jtr[:p] += h[j] * (b - h[j] * a_phi)
                jtr[p + j] += phi_l @ b - h[j] * (phi_l @ a_phi)
        d = 1.0 / np.sqrt(np.maximum(np.diag(jtj), 1e-300))
        e, v = np.linalg.eigh(jtj * np.outer(d, d))
        keep = e > 1e-10 * e[-1]
        rank = int(keep.sum())
        step = d * ((v[:, keep] / e[keep]) @ (v[:, keep].T @ (d * jtr)))
        phi, h = phi + step[:p], h + step[p:]
        if np.max(np.abs(step[p:]) / np.maximum(np.abs(h), 1e-300)) < 1e-12:
            break
    ssr = 0.0
    for ne, load in zip(runs, loads):
        for j in range(n):
            phi_l = phi if load is None else phi + load
            ssr += float(ne.ttt_raw[j] - 2 * h[j] * ne.ytt_raw[j] @ phi_l + h[j] ** 2 * phi_l @ ne.yty_raw[j] @ phi_l)
    return phi, h, jtj, ssr, rank


def global_gains(unloaded: Sequence[NormalEquations], loaded: Sequence[NormalEquations], load_phi: np.ndarray,
                 nominal: np.ndarray, gear_ratio: np.ndarray | None = None) -> DriveGains:
    """Drive gains from runs without and with a known load (method (ii), module docstring).

    Args:
        unloaded: normal equations of the runs without the load; loaded: with it. Both of a
            regressor whose friction terms include ``Ia`` on every joint (no known torque is
            subtracted from τ: the armature scales with φ, not with g).
        load_phi: (p,) the known load in the regressor's standard parameters (zeros except
            the columns of the link it is fixed to).
        nominal: (n,) the motors file's N·K [N·m/A] the logs were converted with.
        gear_ratio: (n,) N, or None.

    Raises:
        InputError: no loaded run, or mismatched shapes.
    """
    if not loaded:
        raise InputError("--drive-gains global: needs a run with the known payload; give --loaded RUN.mcap")
    runs = list(unloaded) + list(loaded)
    joints, names = runs[0].joints, runs[0].names
    if any((ne.joints, ne.names) != (joints, names) for ne in runs):
        raise InputError("--drive-gains global: runs were accumulated with different joints or parameters")
    n, p = len(joints), len(names)
    load_phi = np.asarray(load_phi, dtype=float)
    if load_phi.shape != (p,):
        raise InputError(f"known payload: expected {p} standard parameters, got {load_phi.shape}")
    total = [np.zeros((p + n, p + n)), np.zeros(p + n), 0.0]
    for k, ne in enumerate(runs):
        load = load_phi if k >= len(unloaded) else None
        g, h, c = _augmented(ne, load, False)
        total[0] += g
        total[1] += h
        total[2] += c
    gram, h, _ = total
    d = 1.0 / np.sqrt(np.maximum(np.diag(gram), 1e-300))
    gn = gram * np.outer(d, d)
    eig, vec = np.linalg.eigh(gn)
    keep = eig > 1e-10 * eig[-1]
    inv = (vec[:, keep] / eig[keep]) @ vec[:, keep].T * np.outer(d, d)
    theta = -inv @ h  # the linear start: biased toward 0 by the noise in τ (errors in variables)
    loads = [None] * len(unloaded) + [load_phi] * len(loaded)
    phi, hh, jtj, ssr, rank = _gauss_newton(runs, loads, theta[:p], theta[p:], n, p)
    rows = sum(ne.n_samples for ne in runs) * n
    sigma2 = max(ssr, 0.0) / max(rows - rank, 1)
    dj = 1.0 / np.sqrt(np.maximum(np.diag(jtj), 1e-300))
    ej, vj = np.linalg.eigh(jtj * np.outer(dj, dj))
    keep = ej > 1e-10 * ej[-1]
    cov_h = sigma2 * ((vj[:, keep] / ej[keep]) @ vj[:, keep].T * np.outer(dj, dj))
    theta = np.concatenate([phi, 1.0 / hh])
    # g = 1/h: var(g) = var(h) / h⁴
    cov = np.zeros_like(cov_h)
    cov[p:, p:] = cov_h[p:, p:] / np.outer(hh**2, hh**2)
    vec, d = vj, dj
    null = vec[:, ~keep] / d[:, None]
    notes = []
    out = []
    for j, joint in enumerate(joints):
        gj, sj = float(theta[p + j]), float(math.sqrt(max(cov[p + j, p + j], 0.0)))
        gear = None if gear_ratio is None else float(gear_ratio[j])
        touches = null.size and np.max(np.abs(null[p + j])) > 1e-6 * np.max(np.abs(null))
        rmse = float(math.sqrt(max(ssr, 0.0) / max(rows, 1)))
        # a joint the load does not reach: its rows are homogeneous, the least squares sends
        # its φ and g toward 0 together (or leaves a free scale); a real gain is near nominal
        if touches or not (0.5 < gj < 2.0 and sj < _MAX_REL_STD * gj):
            reason = (f"{joint}: the known payload does not load this joint (its gain scales freely with the arm's "
                      "parameters); put the payload on a link this joint carries")
            notes.append(reason)
            out.append(JointGain(joint, None, None, float(nominal[j]), gear, rmse=rmse, refused=reason))
            continue
        out.append(JointGain(joint, gj * float(nominal[j]), sj * float(nominal[j]), float(nominal[j]), gear,
                             rmse=rmse))
    return DriveGains("global", tuple(out), sum(ne.n_samples for ne in runs), tuple(notes))


def motors_yaml_text(gains: DriveGains, content: dict) -> str:
    """A motors YAML (:mod:`sysid.model.motors_yaml` format) with the identified K written in.

    Args:
        gains: identified gains; refused joints keep the file's K.
        content: the motors file's parsed content (``defaults``, ``joints``); not modified.

    Raises:
        InputError: a fitted joint is not in the file or has no gear ratio.
    """
    import copy

    import yaml

    out = copy.deepcopy(content)
    # YAML anchors (``r_joint2: *shoulder``) load as one shared dict: give each joint its own
    joints = out["joints"] = {name: copy.deepcopy(entry) for name, entry in (out.get("joints") or {}).items()}
    defaults = out.get("defaults") or {}
    for g in gains.joints:
        if g.torque_per_amp is None:
            continue
        entry = joints.get(g.joint)
        gear = (entry or {}).get("gear_ratio", defaults.get("gear_ratio"))
        if entry is None or not gear:
            raise InputError(f"motors file: no entry with a gear ratio for {g.joint}; cannot write its identified K")
        entry["torque_constant"] = float(g.torque_per_amp / float(gear))
    header = (f"# torque constants identified by sysid ({gains.method} method; their std are in params.json); "
              "other values as in the motors file\n")
    return header + yaml.safe_dump(out, sort_keys=False)
