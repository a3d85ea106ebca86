"""params.json (schema ``sysid.params/2``): the file form of :class:`~sysid.regressor.identified.IdentifiedModel`.

The file holds the robot and its identified joints, every standard parameter
``{name, value, nominal, lower, upper, std}``, the base parameters (names, combinations,
values, std, covariance, relative std, the standard→base map), friction and motor terms, the
drives the fit used (``drives``: every movable joint's motors-file entry,
:mod:`sysid.regressor.identified_drives`; files of schema ``sysid.params/1`` lack it and are
still read), a
``fit`` block with the figures a reviewer checks (RMSE per joint and in total on training and
validation data, condition number, solver status, consistency, preprocessing, inputs' sha256)
and, after ``sysid fit --payload``, a ``payload`` object. Non-finite numbers are written as
``null`` (:func:`sysid.jsonable.to_jsonable`) and read back as ±inf (bounds) or NaN.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from sysid.atomic import atomic_write_text
from sysid.errors import InputError
from sysid.jsonable import to_jsonable
from sysid.regressor.identified import READABLE_SCHEMAS, SCHEMA, BaseBlock, IdentifiedModel, StandardParameters
from sysid.paths import read_input_bytes, shown

__all__ = ["finite_or_none", "model_from_dict", "model_to_dict", "read_content", "rel_std_or_null", "write_content"]

#: Top-level keys this version reads; any other is kept in ``IdentifiedModel.extra``.
_KNOWN = ("schema", "created", "robot", "robot_source", "robot_urdf", "joints", "links", "locked_joints_deg",
          "limits", "drives", "friction_model", "parameters", "base_parameters", "friction", "motors", "fit", "payload")


def finite_or_none(x: float) -> float | None:
    """``x`` as a float, None where it is not finite (what params.json writes as ``null``)."""
    x = float(x)
    return x if math.isfinite(x) else None


def rel_std_or_null(values: np.ndarray, rel_std_percent: np.ndarray) -> dict[str, Any]:
    """``rel_std_percent`` with ``null`` where the value is 0 (was 1e300: std over a 1e-300 floor), and the reason."""
    out: dict[str, Any] = {"rel_std_percent": [None if v == 0.0 else finite_or_none(r)
                                               for v, r in zip(values, rel_std_percent)]}
    if (np.asarray(values) == 0.0).any():
        out["rel_std_percent_null"] = "null where the value is 0: a relative std is undefined, see std"
    return out


def _optional(key: str, value: Any) -> dict[str, Any]:
    return {} if value is None else {key: value}


def model_to_dict(model: IdentifiedModel) -> dict[str, Any]:
    """The params.json content of a model (keys in the file's order)."""
    s, b = model.standard, model.base
    num = finite_or_none
    parameters = [{"name": n, "value": float(v), "nominal": float(nom), "lower": num(lo), "upper": num(hi), "std": num(sd)}
                  for n, v, nom, lo, hi, sd in zip(s.names, s.values, s.nominal, s.lower, s.upper, s.std)]
    base = {"names": list(b.names), "combinations": list(b.combinations), "values": b.values.tolist(),
            "std": b.std.tolist(),
            **_optional("cov", None if b.cov is None else b.cov.tolist()),  # a payload fit propagates it
            **rel_std_or_null(b.values, b.rel_std_percent),
            "base_index": list(b.base_index), "E": b.E.tolist()}
    return {
        "schema": SCHEMA,
        **_optional("created", model.created),
        "robot": model.robot_name,
        **_optional("robot_source", model.robot_source),
        "robot_urdf": model.robot_urdf,
        "joints": list(model.joints),
        "links": list(model.links),
        **_optional("locked_joints_deg", None if model.locked_joints_deg is None else dict(model.locked_joints_deg)),
        **_optional("limits", None if model.limits is None else {j: dict(v) for j, v in model.limits.items()}),
        **_optional("drives", None if model.drives is None else {j: dict(v) for j, v in model.drives.items()}),
        "friction_model": {"terms": {j: list(model.friction_terms[j]) for j in model.joints},
                           "coulomb_eps": model.coulomb_eps,
                           **({} if model.stribeck_velocity is None else
                              {"stribeck_velocity": model.stribeck_velocity})},
        "parameters": parameters,
        "base_parameters": base,
        "friction": {j: dict(terms) for j, terms in model.friction.items()},
        "motors": {j: None if m is None else dict(m) for j, m in model.motors.items()},
        "fit": dict(model.fit),
        **_optional("payload", None if model.payload is None else dict(model.payload)),
        **dict(model.extra),
    }


def _floats(values: Any, fill: float = math.nan) -> np.ndarray:
    return np.array([fill if v is None else float(v) for v in values], dtype=float)


def model_from_dict(content: Mapping[str, Any], where: str = "params") -> IdentifiedModel:
    """The :class:`IdentifiedModel` of a params.json content.

    Raises:
        InputError: wrong schema or malformed content, naming ``where``.
    """
    if not isinstance(content, Mapping) or content.get("schema") not in READABLE_SCHEMAS:
        raise InputError(f"{where}: schema is {content.get('schema') if isinstance(content, Mapping) else None!r}, "
                         f"expected {SCHEMA!r} (or an older {', '.join(READABLE_SCHEMAS[:-1])}); give a params file "
                         "written by sysid fit")
    try:
        joints = tuple(content["joints"])
        params = content["parameters"]
        standard = StandardParameters(
            tuple(p["name"] for p in params), _floats(p["value"] for p in params),
            _floats(p["nominal"] for p in params), _floats((p.get("lower") for p in params), -math.inf),
            _floats((p.get("upper") for p in params), math.inf), _floats(p.get("std") for p in params))
        bad = [(n, v) for n, v in zip(standard.names, standard.values) if not math.isfinite(v)]
        if bad:  # sysid fit writes a finite value for every parameter: the file was edited or damaged
            name, value = bad[0]
            raise InputError(f"{where}: parameter {name} has value {shown(value)} (a finite number expected"
                             f"{f'; {len(bad) - 1} more' if len(bad) > 1 else ''}); the file was edited or damaged: "
                             "fit again")
        b = content["base_parameters"]
        values, std = _floats(b["values"]), _floats(b["std"])
        rel = (_floats(b["rel_std_percent"]) if "rel_std_percent" in b
               else 100.0 * std / np.maximum(np.abs(values), 1e-300))
        base = BaseBlock(tuple(b["names"]), tuple(b["combinations"]), values, std,
                         None if b.get("cov") is None else np.array(b["cov"], dtype=float), rel,
                         tuple(b["base_index"]), np.array(b["E"], dtype=float))
        fm = content["friction_model"]
        urdf = content["robot_urdf"]
        if not isinstance(urdf, str) or "<robot" not in urdf:  # a path here would be followed anywhere
            raise InputError(f"robot_urdf: expected the robot's URDF text (sysid fit stores it there), got "
                             f"{shown(urdf)!r}; a params file does not point to other files: fit again")
        return IdentifiedModel(
            robot_name=content["robot"], robot_source=content.get("robot_source"), robot_urdf=content["robot_urdf"],
            joints=joints, links=tuple(content["links"]), locked_joints_deg=content.get("locked_joints_deg"),
            limits=content.get("limits"), friction_terms={j: tuple(fm["terms"][j]) for j in joints},
            coulomb_eps=fm["coulomb_eps"], standard=standard, base=base,
            friction={j: {t: float(v) for t, v in terms.items()} for j, terms in content["friction"].items()},
            motors=dict(content["motors"]), fit=dict(content["fit"]), payload=content.get("payload"),
            created=content.get("created"), extra={k: v for k, v in content.items() if k not in _KNOWN},
            stribeck_velocity=None if fm.get("stribeck_velocity") is None else float(fm["stribeck_velocity"]),
            drives=content.get("drives"))
    except KeyError as exc:
        raise InputError(f"{where}: malformed params file (missing {exc}); re-run sysid fit") from None
    except (TypeError, ValueError, AttributeError) as exc:
        if isinstance(exc, InputError):
            raise InputError(f"{where}: {exc}") from None
        raise InputError(f"{where}: malformed params file ({type(exc).__name__}: {exc}); re-run sysid fit") from None


def write_content(content: Mapping[str, Any], path: str | Path, fmt: str = "json") -> Path:
    """Write params content as JSON or YAML, atomically."""
    content = to_jsonable(dict(content))
    if fmt == "json":
        text = json.dumps(content, indent=2) + "\n"
    elif fmt == "yaml":
        import yaml

        text = yaml.safe_dump(content, sort_keys=False, width=120)
    else:
        raise InputError(f"params format must be json or yaml, got {fmt!r}")
    return atomic_write_text(path, text)


def read_content(path: Path) -> Any:
    """The parsed content of a params.json (or .yaml) file.

    Raises:
        InputError: missing file or text that does not parse.
    """
    if not path.is_file():
        raise InputError(f"{path}: params file not found; run sysid fit -o {path.name} first")
    text = read_input_bytes(path, what="params file").decode("utf-8", errors="replace")  # within the size limit
    try:
        if path.suffix in (".yaml", ".yml"):
            from sysid.yaml12 import safe_load as safe_load_yaml

            return safe_load_yaml(text)
        return json.loads(text)
    except Exception as exc:  # json/yaml errors
        raise InputError(f"{path}: cannot parse ({type(exc).__name__}); give a params file written by sysid fit") from None
