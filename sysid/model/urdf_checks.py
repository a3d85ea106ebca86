"""What a URDF says that its loader would lose silently: non-finite inertials and mimic joints.

urdfdom drops an ``<inertial>`` whose mass or inertia is ``nan`` or ``inf`` (the link becomes
massless, and excite, record and fit carry on with a wrong model), so those are refused here,
naming the link. A ``<mimic>`` joint follows another joint; pinocchio builds it as an
independent joint. sysid does not identify it as one: it is left out of the default
identified set (locked, at 0 or its nearest limit unless ``--lock`` says otherwise) and
refused when named in ``--joints``.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

from sysid.errors import ModelError

__all__ = ["check_inertials", "mimic_joints"]

_INERTIA = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


def _root(text: str) -> ET.Element | None:
    """The parsed XML, or None (a malformed file is the loader's to report)."""
    try:
        return ET.fromstring(text)
    except (ET.ParseError, ValueError):
        return None


def _number(text: str | None) -> float | None:
    try:
        return float(text) if text is not None else None
    except ValueError:
        return math.nan


def _short(text: str | None) -> str:
    text = "" if text is None else str(text)
    return text if len(text) <= 24 else text[:21] + "..."


def check_inertials(text: str, where: str) -> None:
    """Refuse a link whose inertial mass, inertia or origin is not a finite number.

    Args:
        text: the URDF XML.
        where: the file name for the message.

    Raises:
        ModelError: names the link and the attribute; a negative mass is refused too.
    """
    root = _root(text)
    if root is None:
        return
    for link in root.iter("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        name = link.get("name", "?")
        fix = "give finite numbers (kg, kg·m², m) or remove the <inertial> element"
        mass = inertial.find("mass")
        if mass is not None:
            value = _number(mass.get("value"))
            if value is None or not (math.isfinite(value) and value >= 0.0):
                raise ModelError(f"{where}: link {name!r}: inertial mass {_short(mass.get('value'))!r} is not a "
                                 f"finite number >= 0; {fix}")
        inertia = inertial.find("inertia")
        for key in _INERTIA if inertia is not None else ():
            value = _number(inertia.get(key))
            if value is not None and not math.isfinite(value):
                raise ModelError(f"{where}: link {name!r}: inertia {key}={_short(inertia.get(key))!r} is not a "
                                 f"finite number; {fix}")
        origin = inertial.find("origin")
        for key in ("xyz", "rpy") if origin is not None else ():
            words = (origin.get(key) or "").split()
            if any(not math.isfinite(_number(w)) for w in words):  # type: ignore[arg-type]
                raise ModelError(f"{where}: link {name!r}: inertial origin {key}={_short(origin.get(key))!r} is not "
                                 f"finite; {fix}")


def mimic_joints(text: str) -> dict[str, str]:
    """Joint name -> the joint it mimics, for every ``<joint>`` with a ``<mimic>`` element."""
    root = _root(text)
    if root is None:
        return {}
    out = {}
    for joint in root.iter("joint"):
        mimic = joint.find("mimic")
        if mimic is not None and joint.get("name"):
            out[joint.get("name")] = mimic.get("joint", "?")
    return out
