"""The identified model: what a fit identified, in one record the fit builds once.

:class:`IdentifiedModel` holds the robot the fit ran on (its identified joints, links, lock
angles and the joint limits the fit used), the standard parameters with their nominal values,
bounds and std, the base parameters (names, combinations, values, std, covariance, the
standard→base map E), the friction terms of each joint, the motors block (gear, K, armature,
an identified drive gain), an optional payload and the fit's metadata (kept as data).

``sysid fit`` builds it from its result (:func:`sysid.estimation.identified_model`) and writes
it as params.json (schema ``sysid.params/2``, :mod:`sysid.regressor.identified_io`); export,
replay, scenarios, gravity compensation, reach and the report take it directly, in memory or
through :meth:`IdentifiedModel.load`. It lives in the regressor layer, right above the robot
model, because its parameters are the regressor's and its friction is evaluated with the
friction-term table (:mod:`sysid.regressor.friction`); every stage may import it.

The model is self-contained: its ``drives`` (:mod:`sysid.regressor.identified_drives`) are the
motors file the fit used, so :meth:`IdentifiedModel.rebuild_robot` gives the robot with its
motors, and :meth:`IdentifiedModel.robot_with_drives` puts them on a robot a command loaded
(or checks a ``--motors`` given again against them).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from sysid.errors import InputError, JointMismatchError
from sysid.regressor.identified_drives import drives_data, robot_with_drives

if TYPE_CHECKING:  # annotations only: the model layer is imported where a robot is built
    from sysid.model import RobotSpec

__all__ = ["READABLE_SCHEMAS", "SCHEMA", "BaseBlock", "IdentifiedModel", "StandardParameters"]

SCHEMA = "sysid.params/2"
#: Every schema this version reads (``sysid.params/1``: no ``drives`` block, rebuilt from the others).
READABLE_SCHEMAS = ("sysid.params/1", SCHEMA)

#: The ten inertial parameters of a link, in the order of ``pin.Inertia.FromDynamicParameters``.
_LINK_KEYS = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")


def _frozen(values: Any) -> np.ndarray:
    out = np.array(values, dtype=float)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class StandardParameters:
    """The identified standard parameters φ.

    Attributes:
        names: (p,) ``link.m``, ``joint.fv``, ...
        values: (p,) identified values (SI).
        nominal: (p,) nominal values (SI).
        lower, upper: (p,) bounds of the fit (±inf where unbounded).
        std: (p,) standard deviation where the parameter is a base parameter on its own, else NaN.
    """

    names: tuple[str, ...]
    values: np.ndarray
    nominal: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    std: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "names", tuple(self.names))
        p = len(self.names)
        for key in ("values", "nominal", "lower", "upper", "std"):
            arr = _frozen(getattr(self, key))
            if arr.shape != (p,):
                raise InputError(f"standard parameters: {key} has shape {arr.shape}, expected ({p},) like the names")
            object.__setattr__(self, key, arr)
        if len(set(self.names)) != p:
            raise InputError("standard parameters: names repeat; re-run sysid fit")


@dataclass(frozen=True, eq=False)
class BaseBlock:
    """The identified base parameters β = E φ.

    Attributes:
        names: (r,) base columns; combinations: (r,) each one's expression in standard parameters.
        values: (r,) identified β; std: (r,) standard deviations.
        cov: (r, r) covariance [SI units squared], or None (files written before it was kept).
        rel_std_percent: (r,) 100·std/|β|, NaN where β is 0 (set so here whatever is given).
        base_index: (r,) the standard parameter each base column stands on.
        E: (r, p) the standard→base map.
    """

    names: tuple[str, ...]
    combinations: tuple[str, ...]
    values: np.ndarray
    std: np.ndarray
    cov: np.ndarray | None
    rel_std_percent: np.ndarray
    base_index: tuple[int, ...]
    E: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "names", tuple(self.names))
        object.__setattr__(self, "combinations", tuple(self.combinations))
        object.__setattr__(self, "base_index", tuple(int(i) for i in self.base_index))
        r = len(self.names)
        for key in ("values", "std", "rel_std_percent"):
            arr = np.array(getattr(self, key), dtype=float)
            if arr.shape != (r,):
                raise InputError(f"base parameters: {key} has shape {arr.shape}, expected ({r},) like the names")
            if key == "rel_std_percent":  # undefined where the value is 0 (params.json writes null there)
                arr = np.where(self.values == 0.0, np.nan, arr)
            arr.setflags(write=False)
            object.__setattr__(self, key, arr)
        e = _frozen(self.E)
        if e.ndim != 2 or e.shape[0] != r:
            raise InputError(f"base parameters: E has shape {e.shape}, expected ({r}, p)")
        object.__setattr__(self, "E", e)
        if self.cov is not None:
            cov = _frozen(self.cov)
            if cov.shape != (r, r):
                raise InputError(f"base parameters: cov has shape {cov.shape}, expected ({r}, {r})")
            object.__setattr__(self, "cov", cov)
        if len(self.combinations) != r or len(self.base_index) != r:
            raise InputError(f"base parameters: {r} names, {len(self.combinations)} combinations and "
                             f"{len(self.base_index)} base indices; re-run sysid fit")


@dataclass(frozen=True, eq=False)
class IdentifiedModel:
    """What a fit identified (see the module docstring).

    Attributes:
        robot_name: the robot's name; robot_source: where it was loaded from (``bundled:NAME``,
            a path), None in files written before it was kept; robot_urdf: its URDF path.
        joints: (n,) identified joints; links: (n,) the link each joint moves.
        locked_joints_deg: lock angle [deg] of every locked joint (None: not recorded).
        limits: per movable joint its limits as written by :meth:`JointLimits.as_dict` (None:
            not recorded).
        friction_terms: per joint the friction/motor terms of the fit (``fv``, ``fc``, ...).
        coulomb_eps: velocity scale of the smooth Coulomb shape [rad/s].
        standard: the standard parameters; base: the base parameters.
        friction: per joint its identified terms, term → value (SI).
        motors: per joint its motor (gear_ratio, torque_constant, rotor_inertia, current_limit,
            armature_known, and ``identified`` after a drive-gain fit), None without one.
        fit: the fit's metadata block (RMSE, solver, preprocessing, inputs, warnings, ...).
        payload: a payload fitted on the arm (``sysid fit --payload``), or None.
        created: ISO time the file was written (None: not recorded).
        robot: the :class:`sysid.model.RobotSpec` the fit ran on, when built in memory (None
            when loaded from a file: :meth:`robot_spec` rebuilds it).
        extra: top-level entries of a file this version does not know, kept as they were.
        stribeck_velocity: the Stribeck velocity [rad/s] of the fit's ``fs`` terms (None: no
            joint has one; params.json then holds none).
        drives: per movable joint the motors-file entry the fit used (motor, nominal friction,
            limits; :mod:`sysid.regressor.identified_drives`), None in ``sysid.params/1`` files.
    """

    robot_name: str
    robot_source: str | None
    robot_urdf: str
    joints: tuple[str, ...]
    links: tuple[str, ...]
    locked_joints_deg: Mapping[str, float] | None
    limits: Mapping[str, Any] | None
    friction_terms: Mapping[str, tuple[str, ...]]
    coulomb_eps: float
    standard: StandardParameters
    base: BaseBlock
    friction: Mapping[str, Mapping[str, float]]
    motors: Mapping[str, Mapping[str, Any] | None]
    fit: Mapping[str, Any]
    payload: Mapping[str, Any] | None = None
    created: str | None = None
    robot: Any = field(default=None, repr=False)
    extra: Mapping[str, Any] = field(default_factory=dict)
    stribeck_velocity: float | None = None
    drives: Mapping[str, Mapping[str, Any]] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "joints", tuple(self.joints))
        object.__setattr__(self, "links", tuple(self.links))
        object.__setattr__(self, "friction_terms", {j: tuple(t) for j, t in self.friction_terms.items()})
        n = len(self.joints)
        if len(self.links) != n:
            raise InputError(f"identified model: {n} joints but {len(self.links)} links; re-run sysid fit")
        if set(self.friction_terms) != set(self.joints):
            raise InputError(f"identified model: friction terms are given for {sorted(self.friction_terms)}, the "
                             f"joints are {list(self.joints)}; re-run sysid fit")
        if not (math.isfinite(self.coulomb_eps) and self.coulomb_eps >= 0.0):
            raise InputError(f"identified model: coulomb_eps must be >= 0 rad/s, got {self.coulomb_eps!r}")
        p = len(self.standard.names)
        if self.base.E.shape[1] != p:
            raise InputError(f"identified model: E has {self.base.E.shape[1]} columns for {p} standard parameters")
        if any(i < 0 or i >= p for i in self.base.base_index):
            raise InputError("identified model: a base index is outside the standard parameters; re-run sysid fit")
        unknown = sorted((set(self.friction) | set(self.motors)) - set(self.joints))
        if unknown:
            raise InputError(f"identified model: friction or motors of joint(s) {unknown}, which are not identified "
                             f"(joints {list(self.joints)})")
        if self.drives is not None and not (isinstance(self.drives, Mapping) and set(self.joints) <= set(self.drives)
                                            and all(isinstance(v, Mapping) for v in self.drives.values())):
            raise InputError(f"identified model: drives must give a motors-file entry for every identified joint "
                             f"{list(self.joints)}; re-run sysid fit")
        if self.robot is not None and tuple(self.robot.joints) != self.joints:
            raise JointMismatchError(f"identified model: the robot has joints {list(self.robot.joints)}, the "
                                     f"parameters {list(self.joints)}")

    # --- parameters ---------------------------------------------------------------------------
    @property
    def names(self) -> tuple[str, ...]:
        """(p,) standard parameter names."""
        return self.standard.names

    @property
    def values(self) -> np.ndarray:
        """(p,) identified standard parameters (SI)."""
        return self.standard.values

    def value(self, name: str) -> float:
        """One standard parameter's identified value.

        Raises:
            InputError: no parameter of that name.
        """
        try:
            return float(self.standard.values[self.standard.names.index(name)])
        except ValueError:
            raise InputError(f"identified model has no parameter {name!r}; its parameters are like "
                             f"{list(self.standard.names[:3])}") from None

    def link_parameters(self) -> np.ndarray:
        """(10 n,) the links' identified inertial parameters, link by link (``m, mx, ..., Izz``)."""
        return np.concatenate([[self.value(f"{link}.{key}") for key in _LINK_KEYS] for link in self.links])

    # --- friction and motors ------------------------------------------------------------------
    def friction_model(self):
        """The fit's :class:`sysid.regressor.FrictionModel` (its terms per joint, Coulomb eps, Stribeck velocity)."""
        from sysid.regressor.friction import DEFAULT_STRIBECK_VELOCITY, FrictionModel

        velocity = DEFAULT_STRIBECK_VELOCITY if self.stribeck_velocity is None else float(self.stribeck_velocity)
        return FrictionModel(self.joints, tuple(self.friction_terms[j] for j in self.joints), float(self.coulomb_eps),
                             velocity)

    def friction_arrays(self) -> dict[str, np.ndarray]:
        """Per-joint friction terms as (n,) arrays, one per term of the table (0 where absent), and ``eps``."""
        from sysid.regressor.friction import TERMS

        out = {t: np.array([self.friction.get(j, {}).get(t, 0.0) for j in self.joints], dtype=float) for t in TERMS}
        out["eps"] = np.full(len(self.joints), float(self.coulomb_eps))
        return out

    def friction_torque(self, dq: np.ndarray, q: np.ndarray | None = None) -> np.ndarray:
        """τ_f [N·m] of the identified friction terms (the table's laws: fv q̇ + fc s(q̇) + fo + ...; armature excluded).

        Args:
            dq: (..., n) joint velocities [rad/s].
            q: (..., n) positions [rad], needed for load-dependent Coulomb friction (it acts on
                the gravity torque of the nominal model the fit ran on, :meth:`robot_spec`).

        Returns:
            (..., n) friction torque [N·m].
        """
        model = self.friction_model()
        gravity = None
        if model.needs_gravity:
            from sysid.regressor.load import NominalGravity

            gravity = NominalGravity(self.robot_spec().model)
        return model.law(self.friction, gravity).torque(np.asarray(dq, dtype=float), q=q)

    def armature_known(self) -> np.ndarray:
        """(n,) the armature [kg·m²] the fit took as known (motors block; 0 without a motor)."""
        return np.array([float((self.motors.get(j) or {}).get("armature_known", 0.0)) for j in self.joints])

    def armature(self) -> np.ndarray:
        """(n,) armature [kg·m²] of the identified model: identified where it was, else the known value."""
        return self.armature_known() + self.friction_arrays()["Ia"]

    # --- the robot and its pinocchio model ----------------------------------------------------
    def locked_rad(self) -> dict[str, float]:
        """Lock angle [rad] of every locked joint."""
        return {k: math.radians(v) for k, v in (self.locked_joints_deg or {}).items()}

    def missing_motors(self) -> tuple[str, ...]:
        """The identified joints the fit had no motor for (gear 1, K 1, no rotor inertia assumed)."""
        joints = drives_data(self)["joints"]
        return tuple(j for j in self.joints if "gear_ratio" not in joints.get(j, {}))

    def rebuild_robot(self):
        """The :class:`sysid.model.RobotSpec` rebuilt from the record: kinematics from the stored
        URDF, identified joints and lock angles, and the drives the fit used (motors, nominal
        friction, joint limits)."""
        from sysid.model.robot import robot_from_urdf

        return robot_from_urdf(self.robot_urdf, drives_data(self), joints=self.joints, locked=self.locked_rad(),
                               name=self.robot_name, source=self.robot_source or "")

    def robot_with_drives(self, robot, motors_given: bool, where: str = "params"):
        """The robot a command loaded with the drives this model was fitted with, or, when the user
        gave ``--motors`` again (``motors_given``), that robot after checking its drives agree
        (:func:`sysid.regressor.identified_drives.robot_with_drives`).

        Raises:
            MotorSpecError: ``--motors`` disagrees with the fit's (one line naming field and joint).
            JointMismatchError: the robot's identified joints differ from the model's.
        """
        self._check_joints(robot)
        return robot_with_drives(self, robot, motors_given, where)

    def robot_spec(self):
        """The robot the fit ran on: the one held in memory, else :meth:`rebuild_robot`."""
        return self.robot if self.robot is not None else self.rebuild_robot()

    def check_robot(self, robot, where: str = "params") -> None:
        """Check ``robot`` is the one the parameters were fitted on (name and identified joints).

        Raises:
            JointMismatchError: another robot, or other joints.
        """
        if self.robot_name != robot.name:
            raise JointMismatchError(f"{where}: parameters were fitted on robot {self.robot_name!r}, not "
                                     f"{robot.name!r}; give the params.json of this robot")
        self._check_joints(robot)

    def _check_joints(self, robot) -> None:
        if tuple(robot.joints) != self.joints:
            raise JointMismatchError(
                f"params were fitted for joints {list(self.joints)}, the robot has {list(robot.joints)}; "
                "load the robot with the same --joints"
            )

    def pinocchio_model(self, robot: RobotSpec | None = None) -> pin.Model:
        """A copy of the robot's pinocchio model with the identified link inertias and armature.

        Args:
            robot: the robot to take the kinematics from (default :meth:`robot_spec`).

        Raises:
            JointMismatchError: the robot's identified joints differ from the model's.
        """
        robot = self.robot_spec() if robot is None else robot
        self._check_joints(robot)
        model = robot.model.copy()
        phi = self.link_parameters()
        for k in range(len(self.links)):
            model.inertias[k + 1] = pin.Inertia.FromDynamicParameters(phi[10 * k:10 * k + 10])
        model.armature[:] = self.armature()
        return model

    # --- variants and files -------------------------------------------------------------------
    def with_payload(self, payload: Mapping[str, Any]) -> IdentifiedModel:
        """The same model with a fitted payload object (``sysid fit --payload``)."""
        return replace(self, payload=dict(payload))

    def with_motor_entries(self, key: str, entries: Mapping[str, Any]) -> IdentifiedModel:
        """The same model with ``motors[joint][key] = entries[joint]`` for joints that have a motor."""
        motors = {j: (None if m is None else {**m, **({key: entries[j]} if j in entries else {})})
                  for j, m in self.motors.items()}
        return replace(self, motors=motors)

    def to_dict(self) -> dict[str, Any]:
        """The params.json content (schema ``sysid.params/2``)."""
        from sysid.regressor.identified_io import model_to_dict

        return model_to_dict(self)

    @classmethod
    def from_dict(cls, content: Mapping[str, Any], where: str = "params") -> IdentifiedModel:
        """The model of a params.json content.

        Raises:
            InputError: wrong schema or malformed content (``where`` names the source).
        """
        from sysid.regressor.identified_io import model_from_dict

        return model_from_dict(content, where)

    def save(self, path: str | Path, fmt: str | None = None) -> Path:
        """Write params.json (or YAML: ``fmt`` ``yaml``, default from the suffix) atomically."""
        from sysid.regressor.identified_io import write_content

        path = Path(path)
        if fmt is None:
            fmt = "yaml" if path.suffix in (".yaml", ".yml") else "json"
        return write_content(self.to_dict(), path, fmt)

    @classmethod
    def load(cls, path: str | Path) -> IdentifiedModel:
        """Read a params.json (or .yaml) file.

        Raises:
            InputError: missing file, wrong schema, malformed content (one line naming the file).
        """
        from sysid.regressor.identified_io import read_content

        path = Path(path)
        return cls.from_dict(read_content(path), str(path))
