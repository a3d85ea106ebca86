"""Drive-gain identification: the torque per ampere N·K of each joint, two ways.

sysid turns current into torque with ``τ = N·K·I`` (eq. 6) and the motors file's K; data
sheets are off by 10–20 %. Two identifications from the literature:

**(i) From a joint-torque sensor**: :mod:`sysid.estimation.sensor_gains` (:func:`~sysid.estimation.sensor_gains.gains_from_sensor`).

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
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sysid.errors import InputError, JointMismatchError
from sysid.regressor.normal_equations import NormalEquations

__all__ = ["JointGain", "DriveGains", "global_gains", "motors_yaml_text"]

#: Relative std above which an identified gain is reported as not identified.
_MAX_REL_STD: float = 0.2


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
        raise JointMismatchError(f"drive gains: no joint {joint!r}; the joints are {[g.joint for g in self.joints]}")

    def to_dict(self) -> dict:
        """JSON-friendly form: method, notes, per joint entries."""
        return {"method": self.method, "n_samples": self.n_samples, "notes": list(self.notes),
                "joints": {g.joint: g.to_dict() for g in self.joints}}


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


def _gauss_newton(runs, loads, phi, g, n: int, p: int, iterations: int = 30, fixed: np.ndarray | None = None):
    """Maximum likelihood with the noise where it is, in the measured torque::

        τ_j = h_j · Y_j (φ + φ_L),   h_j = 1 / g_j

    solved by Gauss–Newton from the linear solution; returns φ, h, JᵀJ (p+n square, filtered
    sums), the residual sum of squares on the raw sums, and the rank used. ``fixed`` (n,) bool:
    joints whose h stays where it starts (the load does not reach them: their scale is free).
    """
    h = 1.0 / np.where(np.abs(g) > 1e-6, g, 1.0)
    free = np.ones(p + n, dtype=bool)
    if fixed is not None:
        free[p:] = ~np.asarray(fixed, dtype=bool)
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
        sub = jtj[np.ix_(free, free)]
        d = 1.0 / np.sqrt(np.maximum(np.diag(sub), 1e-300))
        e, v = np.linalg.eigh(sub * np.outer(d, d))
        keep = e > 1e-10 * e[-1]
        rank = int(keep.sum())
        step = np.zeros(p + n)
        step[free] = d * ((v[:, keep] / e[keep]) @ (v[:, keep].T @ (d * jtr[free])))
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
    # Whether the known load reaches joint j is structural: its torque on the joint, Σ‖Y_j φ_L‖²
    # over the loaded runs, against the joint's own torque energy. A joint it does not reach has
    # a free scale (g_j against its arm's φ): its g is held at the file's value during the fit
    # and the joint refused. (Leaving that scale to the pseudo-inverse made the other joints'
    # gains depend on the BLAS thread count.)
    reach = np.zeros(n)
    energy = np.zeros(n)
    for ne in loaded:
        reach += np.einsum("i,jik,k->j", load_phi, ne.yty_raw, load_phi)
        energy += ne.ttt_raw
    # 1e-12 of the torque energy: zero up to round-off for a joint on another chain, while a
    # load that moves the torque by 1e-6 of its RMS already passes
    unreached = ~(reach > 1e-12 * np.maximum(energy, 1e-300))
    gram, h, _ = total
    d = 1.0 / np.sqrt(np.maximum(np.diag(gram), 1e-300))
    gn = gram * np.outer(d, d)
    eig, vec = np.linalg.eigh(gn)
    keep = eig > 1e-10 * eig[-1]
    inv = (vec[:, keep] / eig[keep]) @ vec[:, keep].T * np.outer(d, d)
    theta = -inv @ h  # the linear start: biased toward 0 by the noise in τ (errors in variables)
    theta[p:][unreached] = 1.0
    loads = [None] * len(unloaded) + [load_phi] * len(loaded)
    phi, hh, jtj, ssr, rank = _gauss_newton(runs, loads, theta[:p], theta[p:], n, p, fixed=unreached)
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
    notes = []
    out = []
    for j, joint in enumerate(joints):
        gj, sj = float(theta[p + j]), float(math.sqrt(max(cov[p + j, p + j], 0.0)))
        gear = None if gear_ratio is None else float(gear_ratio[j])
        touches = bool(unreached[j])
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
