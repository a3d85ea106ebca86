"""The numbers behind the report's identification figures, from params.json and the recordings.

* :func:`fitted_model` is the identified torque model of an
  :class:`~sysid.regressor.identified.IdentifiedModel` (or a params.json content): the robot (the
  fit's own, else the one params.json records with the drives the fit used, so the known armature
  is the fit's), the regressor with the model's friction terms, φ and the preprocessing.
* :func:`compare_torque` is the paper's Fig. 2 for one recording: measured torque N·K·I
  against the model's torque at the same filtered states, on exactly the samples the fit
  used, so its RMSE equals the ``fit`` block's (a test pins it).
* :func:`parameter_rows` / :func:`base_rows` are the parameter tables, with the simulated
  robot's true values when a recording carries them (``truth`` metadata).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from sysid.errors import InputError

__all__ = ["BaseRow", "FittedModel", "ParameterRow", "TorqueComparison", "base_rows", "compare_torque",
           "fitted_model", "parameter_rows", "true_parameters"]


@dataclass(frozen=True, eq=False)
class FittedModel:
    """The identified torque model of a fit, for the report's figures.

    Attributes:
        robot: the :class:`sysid.model.RobotSpec` it was fitted on.
        regressor: the :class:`sysid.regressor.Regressor` with the fit's friction terms.
        phi: (p,) identified standard parameters (SI).
        preprocessing: the fit's :class:`sysid.signals.Preprocessing`.
        identified: the :class:`~sysid.regressor.identified.IdentifiedModel` it comes from.
    """

    robot: Any
    regressor: Any
    phi: np.ndarray
    preprocessing: Any
    identified: Any


def fitted_model(params) -> FittedModel:
    """The torque model of an :class:`~sysid.regressor.identified.IdentifiedModel` or a params.json
    content (see the module docstring).

    Raises:
        InputError: a malformed content, or parameter names that differ from the robot's regressor.
    """
    from sysid.regressor.identified import IdentifiedModel
    from sysid.regressor import Regressor
    from sysid.signals import Preprocessing

    identified = params if isinstance(params, IdentifiedModel) else IdentifiedModel.from_dict(params, "params.json")
    # the fit's own robot, else the one it records: its URDF, joints, locks and drives (so the
    # known armature and the current-to-torque gains are the fit's, whatever robot it was)
    robot = identified.robot if identified.robot is not None else identified.rebuild_robot()
    regressor = Regressor(robot, identified.friction_model())
    if identified.names != regressor.names:
        raise InputError("params.json parameter names differ from the robot's regressor; was it fitted on another "
                         "model? re-run sysid fit")
    pre = identified.fit["preprocessing"]
    spec = Preprocessing(**{k: pre[k] for k in ("cutoff_hz", "order", "decimate", "velocity", "trim_s", "torque")},
                         delay_s=float(pre.get("delay_s", 0.0)))  # a fit's delay of the torque behind the kinematics
    return FittedModel(robot, regressor, np.array(identified.values), spec, identified)


@dataclass(frozen=True, eq=False)
class TorqueComparison:
    """Measured against estimated joint torque on one recording (the paper's Fig. 2).

    Attributes:
        label: file name; role: ``train``, ``validation`` or ``recording``.
        joints: (n,) joint names.
        t: (M,) times of the samples used [s].
        measured: (M, n) measured torque N·K·I [N·m] (raw, unfiltered).
        estimated: (M, n) identified model's torque at the filtered states [N·m].
        noise_floor: (n,) torque noise floor N·K·σ_I [N·m] of the recording, or None.
    """

    label: str
    role: str
    joints: tuple[str, ...]
    t: np.ndarray
    measured: np.ndarray
    estimated: np.ndarray
    noise_floor: np.ndarray | None = None

    @property
    def residual(self) -> np.ndarray:
        """(M, n) measured minus estimated [N·m]."""
        return self.measured - self.estimated

    @property
    def rmse(self) -> np.ndarray:
        """(n,) per-joint RMSE [N·m]."""
        return np.sqrt(np.mean(self.residual**2, axis=0))

    @property
    def rmse_total(self) -> float:
        """RMSE over every joint's samples [N·m]."""
        return float(np.sqrt(np.mean(self.residual**2)))


def compare_torque(model: FittedModel, dataset, label: str = "", role: str = "recording") -> TorqueComparison:
    """The identified model's torque on a recording, on the samples the fit keeps.

    Args:
        model: from :func:`fitted_model`.
        dataset: a :class:`sysid.dataset.Dataset` with the model's joints.
        label, role: how the figures name it.
    """
    from sysid.estimation import check_dataset, uniform_dt
    from sysid.signals import Window, process_window

    ds = check_dataset(dataset, model.robot.joints, label or "dataset")
    dt = uniform_dt(ds.t, label or "dataset")
    spec = model.preprocessing
    trim = spec.trim_samples(dt)
    n = ds.n_samples
    if n - 2 * trim < 2:
        raise InputError(f"{label}: {n} samples are fewer than the {2 * trim} the filter trims; record longer")
    s = process_window(ds.t, ds.q, ds.dq, ds.tau, spec, dt, Window(0, n, trim, n - trim), trim)
    k = s.keep
    estimated = model.regressor.torque(s.q[k], s.dq[k], s.ddq[k], model.phi)
    floor = ds.metadata.get("torque_noise_floor_Nm")
    floor = np.array(floor, dtype=float) if floor is not None and len(floor) == len(ds.names) else None
    return TorqueComparison(label, role, tuple(ds.names), s.t[k], s.tau_raw[k], estimated, floor)


def true_parameters(metadata: dict[str, Any], names: tuple[str, ...], joints: tuple[str, ...]) -> np.ndarray | None:
    """(p,) the simulated robot's standard parameters for ``names``, NaN where unknown; None without truth."""
    truth = (metadata or {}).get("truth")
    if not truth or "parameters" not in truth:
        return None
    table = dict(zip(truth["parameters"]["names"], truth["parameters"]["values"]))
    extra = {f"{j}.fo": truth.get("friction_offset", {}).get(j) for j in joints}
    extra.update({f"{j}.Ia": truth.get("armature", {}).get(j) for j in joints})
    return np.array([float(table.get(n, extra.get(n)) if table.get(n, extra.get(n)) is not None else math.nan)
                     for n in names])


@dataclass(frozen=True)
class ParameterRow:
    """One standard parameter.

    Attributes:
        name: ``link.m``, ``joint.fv``, ...; nominal, value, lower, upper: SI values (bounds
            may be ±inf); std: standard deviation when the parameter is a base parameter on
            its own, else NaN; true: the simulated robot's value, or NaN.
        at_bound: ``"lower"``, ``"upper"`` or ``""``.
    """

    name: str
    nominal: float
    value: float
    lower: float
    upper: float
    std: float
    true: float
    at_bound: str

    @property
    def position(self) -> float:
        """Where the value sits in its bounds: 0 at the lower, 1 at the upper (NaN without finite bounds)."""
        width = self.upper - self.lower
        return (self.value - self.lower) / width if math.isfinite(width) and width > 0 else math.nan


def parameter_rows(standard, truth: np.ndarray | None = None, rel_tol: float = 1e-6) -> list[ParameterRow]:
    """The standard-parameter table of an identified model's ``standard`` block
    (:class:`~sysid.regressor.identified.StandardParameters`); a value within ``rel_tol`` of its
    bound width is at the bound."""
    rows = []
    for k, name in enumerate(standard.names):
        lo, hi = float(standard.lower[k]), float(standard.upper[k])
        value = float(standard.values[k])
        width = hi - lo if math.isfinite(hi - lo) else abs(value) + 1.0
        tol = rel_tol * max(width, 1e-12)
        flag = "lower" if math.isfinite(lo) and value <= lo + tol else "upper" if math.isfinite(hi) and value >= hi - tol else ""
        rows.append(ParameterRow(name, float(standard.nominal[k]), value, lo, hi, float(standard.std[k]),
                                 math.nan if truth is None else float(truth[k]), flag))
    return rows


@dataclass(frozen=True)
class BaseRow:
    """One base parameter β_k = E_k·φ.

    Attributes:
        name: the base column; combination: its expression in standard parameters.
        value, std: identified value and standard deviation; rel_std_percent: 100·std/|value|.
        true: E_k·φ_true of the simulated robot, or NaN.
    """

    name: str
    combination: str
    value: float
    std: float
    rel_std_percent: float
    true: float

    @property
    def error_sigma(self) -> float:
        """(value − true)/std: the identification error in standard deviations (NaN without truth)."""
        return (self.value - self.true) / self.std if self.std > 0 and math.isfinite(self.true) else math.nan


def base_rows(base, truth: np.ndarray | None = None) -> list[BaseRow]:
    """The base-parameter table of an identified model's ``base`` block
    (:class:`~sysid.regressor.identified.BaseBlock`; true values from ``truth``, the standard vector,
    when given)."""
    true = base.E @ truth if truth is not None else np.full(len(base.names), math.nan)
    return [BaseRow(n, c, float(v), float(s), float(r), float(tv))
            for n, c, v, s, r, tv in zip(base.names, base.combinations, base.values, base.std, base.rel_std_percent,
                                         true)]
