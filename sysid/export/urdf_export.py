"""The identified robot as a URDF that pinocchio (and controllers) load.

Starting from the robot's own URDF: every locked joint becomes a fixed joint at its lock
angle; the child link of each identified joint receives the identified inertia (which is the
composite of every link rigidly attached to it, as identified), and those other attached
links lose theirs. Viscous and Coulomb friction go into each joint's ``<dynamics damping
friction>``. The armature (reflected rotor inertia) and the offset have no URDF element; they
stay in params.json, which the runtime reads beside the URDF.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin

from sysid.errors import InputError
from sysid.atomic import atomic_write_text
from sysid.export.params import IdentifiedParameters

__all__ = ["identified_urdf", "write_identified_urdf"]


def _fmt(values) -> str:
    return " ".join(repr(float(v) + 0.0) for v in values)


def _origin(joint: ET.Element) -> pin.SE3:
    origin = joint.find("origin")
    xyz = np.zeros(3) if origin is None else np.array([float(v) for v in origin.get("xyz", "0 0 0").split()])
    rpy = np.zeros(3) if origin is None else np.array([float(v) for v in origin.get("rpy", "0 0 0").split()])
    return pin.SE3(pin.rpy.rpyToMatrix(rpy), xyz)


def _set_origin(joint: ET.Element, placement: pin.SE3) -> None:
    origin = joint.find("origin")
    if origin is None:
        origin = ET.SubElement(joint, "origin")
    origin.set("xyz", _fmt(placement.translation))
    origin.set("rpy", _fmt(pin.rpy.matrixToRpy(placement.rotation)))


def identified_urdf(robot, params: IdentifiedParameters) -> str:
    """URDF text of the identified robot.

    Args:
        robot: the :class:`sysid.model.RobotSpec` the parameters were fitted on.
        params: the identified parameters.

    Raises:
        InputError: a link has non-positive identified mass (not representable in URDF;
            fit with --consistency lmi).
    """
    params.model(robot)  # checks the joints match
    root = ET.fromstring(robot.urdf)
    joints = {j.get("name"): j for j in root.findall("joint")}
    links = {link.get("name"): link for link in root.findall("link")}
    parent_joint = {j.find("child").get("link"): j for j in joints.values()}
    identified = dict(zip(params.joints, params.links))

    def group(link: str) -> str | None:
        """The identified joint that carries ``link`` rigidly (None for the fixed base)."""
        while link in parent_joint:
            joint = parent_joint[link]
            if joint.get("name") in identified:
                return joint.get("name")
            link = joint.find("parent").get("link")
        return None

    for name, angle in robot.locked.items():
        joint = joints[name]
        axis = np.array([float(v) for v in (joint.find("axis").get("xyz") if joint.find("axis") is not None
                                            else "1 0 0").split()])
        motion = pin.SE3(pin.exp3(axis / np.linalg.norm(axis) * angle), np.zeros(3))
        if joint.get("type") == "prismatic":
            motion = pin.SE3(np.eye(3), axis / np.linalg.norm(axis) * angle)
        _set_origin(joint, _origin(joint) * motion)
        joint.set("type", "fixed")
        for tag in ("axis", "limit", "dynamics", "safety_controller", "calibration", "mimic"):
            for element in joint.findall(tag):
                joint.remove(element)
    for link_name, link in links.items():
        owner = group(link_name)
        if owner is None:
            continue
        for element in link.findall("inertial"):
            link.remove(element)
        if identified[owner] != link_name:
            continue
        phi = np.array([params.value(f"{link_name}.{s}") for s in ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy",
                                                                    "Ixz", "Iyz", "Izz")])
        if not phi[0] > 0:
            raise InputError(f"identified mass of {link_name} is {phi[0]:.4g} kg, not representable in a URDF; "
                             "fit with --consistency lmi")
        inertia = pin.Inertia.FromDynamicParameters(phi)
        com, ic = inertia.lever, inertia.inertia
        inertial = ET.SubElement(link, "inertial")
        ET.SubElement(inertial, "origin", xyz=_fmt(com), rpy="0 0 0")
        ET.SubElement(inertial, "mass", value=repr(float(inertia.mass)))
        ET.SubElement(inertial, "inertia", **{key: repr(float(ic[i, j])) for key, (i, j) in (
            ("ixx", (0, 0)), ("ixy", (0, 1)), ("ixz", (0, 2)), ("iyy", (1, 1)), ("iyz", (1, 2)), ("izz", (2, 2)))})
    friction = params.friction_arrays()
    for k, name in enumerate(params.joints):
        joint = joints[name]
        for element in joint.findall("dynamics"):
            joint.remove(element)
        ET.SubElement(joint, "dynamics", damping=repr(float(friction["fv"][k])), friction=repr(float(friction["fc"][k])))
    comment = ET.Comment(f" identified by sysid from {params.content.get('robot')}; armature, torque offset and the "
                         f"Coulomb smoothing (eps = {friction['eps'][0] if len(friction['eps']) else 0} rad/s) are in "
                         "params.json ")
    root.insert(0, comment)
    return ET.tostring(root, encoding="unicode")


def write_identified_urdf(robot, params: IdentifiedParameters, path: str | Path) -> Path:
    """Write :func:`identified_urdf` atomically."""
    from sysid.export.payload_export import merged_urdf_of  # issue 18: a fitted payload as a fixed link

    text = merged_urdf_of(identified_urdf(robot, params), params.content)
    return atomic_write_text(path, '<?xml version="1.0"?>\n' + text + "\n")
