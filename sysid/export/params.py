"""params.json (schema ``sysid.params/1``): what a fit identified, and reading it back.

The file holds the robot and its identified joints, every standard parameter
``{name, value, nominal, lower, upper, std}``, the base parameters (names, combinations,
values, relative std, the standard→base map), friction and motor terms, and a ``fit`` block
with the figures a reviewer checks (RMSE per joint and in total on training and validation
data, condition number, solver status, consistency, preprocessing, inputs' sha256). The
runtime (observer, gravity compensation) needs only :func:`load_params` and
:meth:`IdentifiedParameters.model`.
"""

from __future__ import annotations

import json
import math
from datetime import datetime, timezone
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from sysid.errors import InputError, JointMismatchError
from sysid.atomic import atomic_write_text
from sysid.jsonable import to_jsonable
from sysid.regressor.friction import TERMS

__all__ = ["SCHEMA", "params_dict", "write_params", "load_params", "IdentifiedParameters"]

SCHEMA = "sysid.params/1"


def rel_std_or_null(values: np.ndarray, rel_std_percent: np.ndarray) -> dict[str, Any]:
    """``rel_std_percent`` with ``null`` where the value is 0 (was 1e300: std over a 1e-300 floor), and the reason."""
    out: dict[str, Any] = {"rel_std_percent": [None if v == 0.0 else _num(r) for v, r in zip(values, rel_std_percent)]}
    if (np.asarray(values) == 0.0).any():
        out["rel_std_percent_null"] = "null where the value is 0: a relative std is undefined, see std"
    return out


def _num(x: float) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def params_dict(result, extra_fit: dict | None = None) -> dict[str, Any]:
    """The params.json content of a :class:`sysid.estimation.FitResult`.

    Args:
        result: the fit.
        extra_fit: more entries for the ``fit`` block (preprocessing, inputs, validation...).
    """
    reg = result.regressor
    robot = reg.robot
    base = result.base
    std_of_standard = np.full(reg.n_params, np.nan)
    for k, i in enumerate(base.base_index):  # a base column that stands alone has its own std
        if not np.any(base.K[k]):
            std_of_standard[i] = result.beta_std[k]
    parameters = [
        {"name": n, "value": float(v), "nominal": float(nom), "lower": _num(lo), "upper": _num(hi),
         "std": _num(s)}
        for n, v, nom, lo, hi, s in zip(reg.names, result.phi, result.nominal, result.bounds.lower,
                                         result.bounds.upper, std_of_standard)
    ]
    friction = {}
    for i, joint in enumerate(robot.joints):
        terms = {t: float(result.phi[reg.names.index(f"{joint}.{t}")]) for t in reg.friction.terms[i]}
        friction[joint] = terms
    motors = {}
    for joint, motor, arm in zip(robot.joints, robot.motors, reg.armature_known()):
        motors[joint] = None if motor is None else {
            "gear_ratio": motor.gear_ratio, "torque_constant": motor.torque_constant,
            "rotor_inertia": motor.rotor_inertia, "current_limit": _num(motor.current_limit),
            "armature_known": float(arm)}
    fit = {
        "condition_number": result.condition_number,
        "train": result.train.to_dict(robot.joints),
        "validation": [dict(m.to_dict(robot.joints), dataset=name) for name, m in result.validation],
        "solver": {"name": result.qp.solver, "status": result.qp.status, "kkt_residual": result.qp.kkt_residual,
                   "objective": result.qp.objective},
        "bounds": result.bounds.to_dict(),
        "n_samples": result.train.n_samples,
        "physically_consistent": result.physically_consistent,
        "consistency": [{"link": c.link, "consistent": c.consistent, "min_eigenvalue": c.min_eigenvalue,
                         "max_eigenvalue": c.max_eigenvalue} for c in result.consistency],
        "consistency_mode": result.options.consistency,
        "consistency_cost": result.consistency_cost,
        "weighting": result.options.weighting,
        "weights": dict(zip(robot.joints, map(float, result.weights))),
        "sigma_per_joint": dict(zip(robot.joints, map(float, result.sigma))),
        "regularization": result.regularization,
        "warnings": list(result.warnings),
    }
    fit.update(extra_fit or {})
    return {
        "schema": SCHEMA,
        "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "robot": robot.name,
        "robot_source": robot.source,
        "robot_urdf": robot.urdf,
        "joints": list(robot.joints),
        "links": list(robot.link_names),
        "locked_joints_deg": {k: math.degrees(v) for k, v in robot.locked.items()},
        "limits": {j: robot.drives[j].limits.as_dict() for j in robot.movable},
        "friction_model": reg.friction.to_dict(),
        "parameters": parameters,
        "base_parameters": {
            "names": list(base.names), "combinations": list(base.combinations()),
            "values": result.beta.tolist(), "std": result.beta_std.tolist(),
            "cov": result.beta_cov.tolist(),  # full covariance: a payload fit propagates it (issue 18)
            **rel_std_or_null(result.beta, result.beta_rel_std),
            "base_index": base.base_index.tolist(), "E": base.E.tolist()},
        "friction": friction,
        "motors": motors,
        "fit": fit,
    }


def write_params(content: dict[str, Any], path: str | Path, fmt: str = "json") -> Path:
    """Write params content as JSON or YAML, atomically."""
    content = to_jsonable(content)
    if fmt == "json":
        text = json.dumps(content, indent=2) + "\n"
    elif fmt == "yaml":
        import yaml

        text = yaml.safe_dump(content, sort_keys=False, width=120)
    else:
        raise InputError(f"params format must be json or yaml, got {fmt!r}")
    return atomic_write_text(path, text)


@dataclass(frozen=True)
class IdentifiedParameters:
    """A params.json read back.

    Attributes:
        content: the parsed file.
        names: (p,) standard parameter names.
        values: (p,) identified standard parameters.
        joints: identified joints.
        links: link name of each joint.
    """

    content: dict[str, Any]
    names: tuple[str, ...]
    values: np.ndarray
    joints: tuple[str, ...]
    links: tuple[str, ...]

    def value(self, name: str) -> float:
        """One parameter's identified value."""
        return float(self.values[self.names.index(name)])

    def friction_arrays(self) -> dict[str, np.ndarray]:
        """Per-joint friction terms as (n,) arrays, one per term of the table (0 where absent), and ``eps``."""
        out = {t: np.array([self.content["friction"][j].get(t, 0.0) for j in self.joints]) for t in TERMS}
        out["eps"] = np.full(len(self.joints), self.content["friction_model"]["coulomb_eps"])
        return out

    def armature(self) -> np.ndarray:
        """(n,) armature [kg·m²] of the identified model: identified where it was, else the known value."""
        known = np.array([(self.content["motors"][j] or {}).get("armature_known", 0.0) for j in self.joints])
        return known + self.friction_arrays()["Ia"]

    def robot(self):
        """The :class:`sysid.model.RobotSpec` the parameters were fitted on, rebuilt from the file
        (kinematics from the stored URDF, identified joints and lock angles, the joint limits the
        fit used — a motors file may have given them where the URDF has none; no motors)."""
        from sysid.model.robot import robot_from_urdf

        locked = {k: math.radians(v) for k, v in self.content.get("locked_joints_deg", {}).items()}
        return robot_from_urdf(self.content["robot_urdf"], self.limits_as_motors(), joints=self.joints, locked=locked,
                               name=self.content["robot"], source=self.content.get("robot_source", ""))

    def limits_as_motors(self) -> dict[str, Any] | None:
        """The stored joint limits as motors-file data (None for files written before they were kept)."""
        limits = self.content.get("limits")
        if not isinstance(limits, dict):
            return None
        return {"joints": {joint: {"limits": {k: v for k, v in entry.items() if v is not None}}
                           for joint, entry in limits.items()}}

    def model(self, robot) -> pin.Model:
        """A copy of ``robot.model`` with the identified link inertias and armature.

        Raises:
            JointMismatchError: the robot's identified joints differ from the file's.
        """
        if tuple(robot.joints) != self.joints:
            raise JointMismatchError(
                f"params were fitted for joints {list(self.joints)}, the robot has {list(robot.joints)}; "
                "load the robot with the same --joints"
            )
        model = robot.model.copy()
        for k, link in enumerate(self.links):
            phi = np.array([self.value(f"{link}.{s}") for s in ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz",
                                                                 "Iyz", "Izz")])
            model.inertias[k + 1] = pin.Inertia.FromDynamicParameters(phi)
        model.armature[:] = self.armature()
        return model


def load_params(path: str | Path) -> IdentifiedParameters:
    """Read a params.json (or .yaml) file.

    Raises:
        InputError: missing file, wrong schema, malformed content.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: params file not found; run sysid fit -o {path.name} first")
    try:
        text = path.read_text(encoding="utf-8")
        if path.suffix in (".yaml", ".yml"):
            import yaml

            content = yaml.safe_load(text)
        else:
            content = json.loads(text)
    except Exception as exc:  # json/yaml errors
        raise InputError(f"{path}: cannot parse ({type(exc).__name__}); give a params file written by sysid fit") from None
    if not isinstance(content, dict) or content.get("schema") != SCHEMA:
        raise InputError(f"{path}: schema is {content.get('schema') if isinstance(content, dict) else None!r}, "
                         f"expected {SCHEMA!r}; give a params file written by sysid fit")
    try:
        names = tuple(p["name"] for p in content["parameters"])
        values = np.array([p["value"] for p in content["parameters"]], dtype=float)
        return IdentifiedParameters(content, names, values, tuple(content["joints"]), tuple(content["links"]))
    except (KeyError, TypeError) as exc:
        raise InputError(f"{path}: malformed params file (missing {exc}); re-run sysid fit") from None
