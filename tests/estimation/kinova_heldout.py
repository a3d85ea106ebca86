"""Kinova Gen3: does identifying K first improve a current-based arm fit? (README numbers, issue 18)

Three fits of the same model on the identification runs (joints 1–6; joint 7's sensor is dead),
each the ten inertial parameters per link (pinocchio's regressor of gen3_7dof.urdf) plus per
joint a constant, by least squares with a weak ridge toward the URDF's inertias (:data:`RIDGE`):

* **sensor**: the link-side torque sensors, ``τ_s = Y φ + o``;
* **current, nominal K**: ``N·K·I`` with the controller's factor (9.13 / 5.85 N·m/A), with
  motor-side friction and rotor inertia columns ``[q̈, q̇, s(q̇)]``;
* **current, identified K**: the same with each joint's N·K from :func:`gains_from_sensor`
  (instrumented by the URDF's inverse dynamics; joints it refuses keep the controller's factor),
  and for comparison with the forward and the reverse regressions' N·K.

Each is judged on the validation runs (opti_traj_testing1/2) by the RMSE of its link-side
prediction ``Y φ + o`` (the motor-side friction terms dropped) against the torque sensors.
"""

from __future__ import annotations

import numpy as np

from sysid.estimation.sensor_gains import DEAD_SENSOR_NM, gains_from_sensor
from sysid.regressor.friction import DEFAULT_COULOMB_EPS, coulomb_shape

from tests.estimation.kinova_logs import KINOVA_DT, kinova_dir, load_kinova, urdf_torque

__all__ = ["TRAIN", "VALIDATE", "drive_model_heldout", "heldout_comparison"]

TRAIN = ("RunTrajectory1", "Trajectory1", "RecordTrajectory_quadratic")
VALIDATE = ("opti_traj_testing1", "opti_traj_testing2")
NOMINAL = np.array([9.13] * 4 + [5.85] * 3)  # N·m/A: the controller's TorqueCur factor
FITTED = 6  # joints with a working torque sensor
DECIMATE = 10  # 1 kHz -> 100 Hz after the 10 Hz low-pass


def _states(log):
    from scipy.signal import butter, sosfiltfilt

    sos = butter(4, 10.0, fs=1.0 / KINOVA_DT, output="sos")
    f = {k: sosfiltfilt(sos, log[k], axis=0) for k in ("dq", "current", "torque")}
    f["q"] = log["q"]
    f["ddq"] = np.gradient(f["dq"], KINOVA_DT, axis=0)
    edge = 100
    return {k: v[edge:-edge:DECIMATE] for k, v in f.items()}


def _rigid(model, s):
    import pinocchio as pin

    data = model.createData()
    return np.stack([pin.computeJointTorqueRegressor(model, data, q, v, a)
                     for q, v, a in zip(s["q"], s["dq"], s["ddq"])])[:, :FITTED, :]  # (N, 6, 70)


def _motor_side(s, terms: np.ndarray) -> np.ndarray:
    """(N, 6) motor-side torque Ia·q̈ + fv·q̇ + fc·s(q̇) [N·m] with terms (7, 3) per joint."""
    shape = coulomb_shape(s["dq"][:, :FITTED], DEFAULT_COULOMB_EPS)
    t = terms[:FITTED]
    return s["ddq"][:, :FITTED] * t[:, 0] + s["dq"][:, :FITTED] * t[:, 1] + shape * t[:, 2]


def _design(y, s, motor_side: bool):
    """Rows of all joints stacked: [rigid (70), per-joint constant (6), motor-side terms (3·6)]."""
    n_s = y.shape[0]
    blocks = [y, np.broadcast_to(np.eye(FITTED), (n_s, FITTED, FITTED))]
    if motor_side:
        extra = np.zeros((n_s, FITTED, 3 * FITTED))
        shape = coulomb_shape(s["dq"][:, :FITTED], 0.01)
        for j in range(FITTED):
            extra[:, j, 3 * j:3 * j + 3] = np.column_stack([s["ddq"][:, j], s["dq"][:, j], shape[:, j]])
        blocks.append(extra)
    return np.concatenate(blocks, axis=2)


#: Ridge weight toward the URDF's inertias, relative to the largest diagonal entry of the
#: column-normalised normal matrix: the poorly excited directions stay near the data sheet
#: instead of exploding on the validation runs' other poses (min-norm least squares gave
#: 1e5 N·m there). Same for the three fits.
RIDGE = 1e-4


def _ridge(a: np.ndarray, b: np.ndarray, prior: np.ndarray) -> np.ndarray:
    d = 1.0 / np.maximum(np.linalg.norm(a, axis=0), 1e-300)
    an = a * d
    h = an.T @ an
    lam = RIDGE * float(np.max(np.diag(h)))
    y = np.linalg.solve(h + lam * np.eye(len(d)), an.T @ b + lam * prior / d)
    return y * d


def heldout_comparison(extra: dict[str, np.ndarray] | None = None) -> dict:
    """The fits and their validation RMSE against the torque sensors [N·m].

    Args:
        extra: more current-based fits to run, label -> (7,) N·K [N·m/A].
    """
    import pinocchio as pin

    model = pin.buildModelFromUrdf(str(kinova_dir() / "gen3_7dof.urdf"))
    nominal = np.concatenate([model.inertias[k].toDynamicParameters() for k in range(1, model.njoints)])
    ident = [load_kinova(n) for n in TRAIN + tuple(f"joint_{k}_trapez" for k in range(1, 8))]
    cat = {k: np.concatenate([log[k] for log in ident]) for k in ("q", "current", "torque", "dq")}
    gains = gains_from_sensor(cat["current"], cat["torque"], cat["dq"], KINOVA_DT,
                              [f"joint_{k}" for k in range(1, 8)], nominal=NOMINAL,
                              segments=[len(log["q"]) for log in ident], q=cat["q"], model_torque=urdf_torque(), run_names=list(TRAIN + tuple(f"joint_{k}_trapez" for k in range(1, 8))))
    nk_id = np.array([g.torque_per_amp if g.torque_per_amp is not None else NOMINAL[k]
                      for k, g in enumerate(gains.joints)])
    train = [_states(load_kinova(n)) for n in TRAIN]
    val = [_states(load_kinova(n)) for n in VALIDATE]
    y_train = [_rigid(model, s) for s in train]
    y_val = [_rigid(model, s) for s in val]
    shared = gains_from_sensor(cat["current"], cat["torque"], cat["dq"], KINOVA_DT,
                               [f"joint_{k}" for k in range(1, 8)], nominal=NOMINAL,
                               segments=[len(log["q"]) for log in ident], q=cat["q"], model_torque=urdf_torque(),
                               friction_per_run=False)
    motor_fr = np.array([[g.friction[k] if g.torque_per_amp is not None else 0.0 for k in ("Ia", "fv", "fc")]
                         for g in shared.joints])  # (7, 3): the sensor method's motor-side terms
    nk_shared = np.array([g.torque_per_amp if g.torque_per_amp is not None else NOMINAL[k]
                          for k, g in enumerate(shared.joints)])
    nk_rev = np.array([g.reverse if g.reverse is not None else NOMINAL[k] for k, g in enumerate(gains.joints)])
    nk_fwd = np.array([g.forward if g.forward is not None else NOMINAL[k] for k, g in enumerate(gains.joints)])
    out = {"gains": nk_id[:FITTED].tolist(), "gains_reverse": nk_rev[:FITTED].tolist(),
           "gains_forward": nk_fwd[:FITTED].tolist()}
    for label, target, motor in (("sensor", None, False), ("current_nominal_K", NOMINAL, True),
                                 ("current_identified_K_and_motor_friction", nk_shared, False),
                                 ("current_identified_K", nk_id, True), ("current_forward_K", nk_fwd, True),
                                 ("current_reverse_K", nk_rev, True),
                                 *((k, np.asarray(v), True) for k, v in (extra or {}).items())):
        rows = np.concatenate([_design(y, s, motor).reshape(-1, _design(y, s, motor).shape[2])
                               for y, s in zip(y_train, train)])
        rhs = np.concatenate([(s["torque"] if target is None else s["current"] * target)[:, :FITTED].reshape(-1)
                              for s in train])
        if target is not None and not motor:  # K and the motor-side terms from the sensor method, subtracted
            rhs = rhs - np.concatenate([_motor_side(s, motor_fr).reshape(-1) for s in train])
        if target is None:  # the sensor as target: leave out each run's flat (dead) channels, as the gains do
            live = np.concatenate([np.broadcast_to(np.ptp(s["torque"][:, :FITTED], axis=0) >= DEAD_SENSOR_NM,
                                                   s["torque"][:, :FITTED].shape).reshape(-1) for s in train])
            rows, rhs = rows[live], rhs[live]
        prior = np.zeros(rows.shape[1])
        prior[:70] = nominal
        theta = _ridge(rows, rhs, prior)
        link_side = theta[:70 + FITTED]  # rigid body + constant: what the sensor sees
        errors = []
        for y, s in zip(y_val, val):
            pred = np.einsum("njp,p->nj", y, link_side[:70]) + link_side[70:]
            errors.append(pred - s["torque"][:, :FITTED])
        err = np.concatenate(errors)
        # the sensors' zero drifts from run to run (up to 14 N·m on joint 2 between the
        # identification runs, see gains_from_sensor's fo_per_run): also judged with each
        # validation run's mean error per joint removed
        centred = np.concatenate([e - e.mean(axis=0) for e in errors])
        out[label] = {"rmse_total": float(np.sqrt(np.mean(err ** 2))),
                      "rmse_per_joint": np.sqrt(np.mean(err ** 2, axis=0)).tolist(),
                      "rmse_total_offset_removed": float(np.sqrt(np.mean(centred ** 2))),
                      "rmse_per_joint_offset_removed": np.sqrt(np.mean(centred ** 2, axis=0)).tolist()}
    return out




def drive_model_heldout(gains_sets: dict[str, np.ndarray] | None = None) -> dict:
    """The drive model alone on the validation runs: the sensor predicted from the current.

    For each N·K (controller's, identified, forward, reverse), ``τ_s = N·K·I − Ia·q̈ − fv·q̇ −
    fc·s(q̇)`` with the motor-side terms refitted for that K (least squares on the identification
    runs with a live sensor, one offset per run), judged on opti_traj_testing1/2 with each run's
    mean error removed (the sensor's zero drifts between runs). No arm model is involved.

    Returns:
        label -> {"gains": (6,), "rmse_per_joint": (6,) [N·m] (joint 1's refused: its sensor
        under-reads), "rmse_joints_2_6": float}.
    """
    ident = [load_kinova(n) for n in TRAIN + tuple(f"joint_{k}_trapez" for k in range(1, 8))]
    cat = {k: np.concatenate([log[k] for log in ident]) for k in ("q", "current", "torque", "dq")}
    gains = gains_from_sensor(cat["current"], cat["torque"], cat["dq"], KINOVA_DT,
                              [f"joint_{k}" for k in range(1, 8)], nominal=NOMINAL,
                              segments=[len(log["q"]) for log in ident], q=cat["q"], model_torque=urdf_torque())
    pick = {"identified": lambda g: g.torque_per_amp, "forward": lambda g: g.forward, "reverse": lambda g: g.reverse}
    sets = {"controller": NOMINAL, **{k: np.array([f(g) if f(g) is not None else NOMINAL[i]
                                                   for i, g in enumerate(gains.joints)]) for k, f in pick.items()},
            **(gains_sets or {})}
    train = [_states(log) for log in ident]
    val = [_states(load_kinova(n)) for n in VALIDATE]
    out = {}
    for label, nk in sets.items():
        rmse = []
        for j in range(FITTED):
            live = [s for s in train if np.ptp(s["torque"][:, j]) >= DEAD_SENSOR_NM]
            x, y = [], []
            for k, s in enumerate(live):
                onehot = np.zeros((len(s["dq"]), len(live)))
                onehot[:, k] = 1.0
                x.append(np.column_stack([s["ddq"][:, j], s["dq"][:, j], coulomb_shape(s["dq"][:, j],
                                                                                       DEFAULT_COULOMB_EPS), onehot]))
                y.append(nk[j] * s["current"][:, j] - s["torque"][:, j])
            c = np.linalg.lstsq(np.vstack(x), np.concatenate(y), rcond=None)[0][:3]
            err = []
            for s in val:
                pred = nk[j] * s["current"][:, j] - np.column_stack(
                    [s["ddq"][:, j], s["dq"][:, j], coulomb_shape(s["dq"][:, j], DEFAULT_COULOMB_EPS)]) @ c
                e = pred - s["torque"][:, j]
                err.append(e - e.mean())
            rmse.append(float(np.sqrt(np.mean(np.concatenate(err) ** 2))))
        out[label] = {"gains": nk[:FITTED].tolist(), "rmse_per_joint": rmse,
                      "rmse_joints_2_6": float(np.sqrt(np.mean(np.square(rmse[1:]))))}
    return out


if __name__ == "__main__":
    import json

    print(json.dumps({"arm": heldout_comparison(), "drive_model": drive_model_heldout()}, indent=1))
