"""Identified dynamics merged into a user's MJCF: geometry kept, dynamics replaced.

The user's model (e.g. MuJoCo's conversion of the same URDF, with meshes, materials, sensors)
keeps everything but the dynamics of the identified joints: the body holding each identified
joint gets the identified ``<inertial>``, the joint ``armature``, ``damping``,
``frictionloss`` and ``range``, and every actuator on it is replaced by one torque motor with
``ctrlrange`` = current limit × N·K. Bodies rigidly attached below an identified body (no
joint of their own) get zero mass: the identified inertia is their composite.

The identified inertia is expressed in the URDF link frame; the merge compiles the result in
MuJoCo and checks that each identified body's frame is that link frame (at
two configurations, ``FRAME_TOLERANCE``) — a model built from another description is refused, not silently
mis-merged. A fit with locked joints is refused too: the locked links' inertia is folded into
the identified links, which a model that keeps those joints movable cannot hold.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin

from sysid.atomic import atomic_write_text
from sysid.errors import FileFormatError, InputError
from sysid.export.engine_model import engine_dynamics
from sysid.export.mjcf_export import _AXES, fmt, joint_dynamics_attributes, not_expressible
from sysid.regressor.identified import IdentifiedModel
from sysid.export.urdf_export import provenance_lines
from sysid.model.xml_text import parse_xml, read_xml_text

__all__ = ["merge_mjcf", "FRAME_TOLERANCE"]

#: Largest difference between a merged body's frame and the URDF link frame [m, rad]: MuJoCo saves
#: XML with 6 significant digits (1.2e-6 measured on a converted URDF); 1e-4 is 0.1 mm.
FRAME_TOLERANCE: float = 1e-4


def _read(path: Path) -> ET.ElementTree:
    if not path.is_file():
        raise FileFormatError(f"--merge {path}: file not found; give the MJCF to merge the identified dynamics into")
    return ET.ElementTree(parse_xml(read_xml_text(path, "--merge"), f"--merge {path}"))  # no entities


def merge_mjcf(robot, params: IdentifiedModel, target: str | Path, output: str | Path,
               allow_inconsistent: bool = False) -> dict:
    """Write ``target`` with the identified dynamics to ``output`` (atomically; target unchanged).

    Returns:
        A summary: projection, what MuJoCo cannot express, the zeroed attached bodies.

    Raises:
        InputError: unreadable target, a joint missing from it, locked joints in the fit, body
            frames that are not the URDF link frames, or a link that is not physical.
    """
    target = Path(target)
    if robot.locked:
        raise InputError(f"--merge: the fit locked {sorted(robot.locked)}; merging needs every movable joint "
                         "identified (fit with --joints all), or export the standalone MJCF")
    tree = _read(target)
    root = tree.getroot()
    if root.tag != "mujoco":
        raise FileFormatError(f"--merge {target}: root element is <{root.tag}>, expected <mujoco>; give an MJCF file")
    for compiler in root.iter("compiler"):
        if compiler.get("inertiafromgeom") == "true":
            raise InputError(f"--merge {target}: compiler inertiafromgeom=\"true\" overrides every <inertial>; set it "
                             "to \"auto\" or \"false\" first")
    dynamics = engine_dynamics(robot, params, allow_inconsistent)
    attrs = joint_dynamics_attributes(params, dynamics, robot)
    parents = {child: parent for parent in root.iter() for child in parent}
    joint_elements = {j.get("name"): j for j in root.iter("joint")}
    missing = [j for j in params.joints if j not in joint_elements]
    if missing:
        raise FileFormatError(f"--merge {target}: no joint named {missing}; the MJCF must name its joints as the URDF does")
    zeroed = []
    for k, name in enumerate(params.joints):
        joint = joint_elements[name]
        body = parents[joint]
        for old in body.findall("inertial"):
            body.remove(old)
        link = dynamics.links[k]
        inertial = ET.Element("inertial", pos=fmt(link.com), mass=fmt(link.mass), fullinertia=fmt(
            [link.inertia[0, 0], link.inertia[1, 1], link.inertia[2, 2], link.inertia[0, 1], link.inertia[0, 2],
             link.inertia[1, 2]]))
        body.insert(0, inertial)
        joint.attrib.update(attrs[name]["joint"])
        stack = [child for child in body if child.tag == "body"]
        while stack:  # rigidly attached descendants: their mass is in the identified composite
            child = stack.pop()
            if child.find("joint") is not None or child.find("freejoint") is not None:
                continue
            for old in child.findall("inertial"):
                child.remove(old)
            child.insert(0, ET.Element("inertial", pos="0 0 0", mass="0", diaginertia="0 0 0"))
            zeroed.append(child.get("name", "?"))
            stack.extend(c for c in child if c.tag == "body")
    actuator = root.find("actuator")
    if actuator is None:
        actuator = ET.SubElement(root, "actuator")
    for element in list(actuator):
        if element.get("joint") in params.joints:
            actuator.remove(element)
    for name in params.joints:
        motor = {"name": f"{name}_motor", "joint": name, "gear": "1"}
        if attrs[name]["ctrl"] is not None:
            motor.update(ctrlrange=fmt([-attrs[name]["ctrl"], attrs[name]["ctrl"]]), ctrllimited="true")
        ET.SubElement(actuator, "motor", **motor)
    unexpressed = not_expressible(params, dynamics)
    lines = provenance_lines(params, dynamics) + [f"merged into {target}: inertial, joint dynamics and motors of the "
                                                  "identified joints replaced; geometry kept"]
    lines += [f"not expressible in MuJoCo: {line}" for line in unexpressed]
    if zeroed:
        lines.append(f"bodies rigidly attached to identified ones, mass set to 0 (in the composite): {zeroed}")
    root.insert(0, ET.Comment("\n  " + "\n  ".join(line.replace("--", "- -") for line in lines) + "\n"))
    text = ET.tostring(root, encoding="unicode")
    _check_frames(robot, params, text, target)
    atomic_write_text(output, text + "\n")
    return {**dynamics.summary(), "not_expressible": unexpressed, "zeroed_bodies": zeroed,
            "warnings": list(dynamics.warnings)}


def _check_frames(robot, params: IdentifiedModel, text: str, target: Path) -> None:
    """Refuse a merge whose identified bodies are not at the URDF link frames."""
    try:
        import mujoco
    except ImportError:
        raise InputError("--merge needs MuJoCo to check the merged model: pip install mujoco") from None
    try:
        spec = mujoco.MjSpec.from_string(text)
        spec.modelfiledir = str(target.parent.resolve())
        mj = spec.compile()
    except Exception as exc:  # MuJoCo raises ValueError with its own multi-line text
        raise InputError(f"--merge {target}: MuJoCo refuses the merged model ({' '.join(str(exc).split())})") from None
    data = mujoco.MjData(mj)
    model = robot.model
    pdata = model.createData()
    rng = np.random.default_rng(0)
    for q in (np.zeros(robot.dof), rng.uniform(-1, 1, robot.dof)):
        for k, name in enumerate(params.joints):
            data.qpos[mj.jnt_qposadr[mj.joint(name).id]] = q[k]
        mujoco.mj_kinematics(mj, data)
        pin.forwardKinematics(model, pdata, q)
        for name in params.joints:
            jid = model.getJointId(name)
            jnt = mj.joint(name).id
            body = mj.jnt_bodyid[jnt]
            errors = [float(np.max(np.abs(mj.jnt_pos[jnt])))]
            short = model.joints[jid].shortname().removeprefix("JointModel")
            axis = np.array(_AXES.get(short) or tuple(model.joints[jid].extract().axis), dtype=float)
            errors.append(float(np.max(np.abs(mj.jnt_axis[jnt] - axis / np.linalg.norm(axis)))))
            parent = model.parents[jid]
            if parent > 0:  # pose relative to the parent identified body (the world placement is the user's)
                pbody = mj.jnt_bodyid[mj.joint(model.names[parent]).id]
                rel_mj = pin.SE3(data.xmat[pbody].reshape(3, 3), data.xpos[pbody]).actInv(
                    pin.SE3(data.xmat[body].reshape(3, 3), data.xpos[body]))
                rel_pin = pdata.oMi[parent].actInv(pdata.oMi[jid])
                errors.append(float(np.max(np.abs(rel_mj.translation - rel_pin.translation))))
                errors.append(float(np.max(np.abs(rel_mj.rotation - rel_pin.rotation))))
            if max(errors) > FRAME_TOLERANCE:
                raise InputError(f"--merge {target}: body of joint {name} is {max(errors):.3g} (m or rad) from the URDF "
                                 "link frame; merge into an MJCF built from the same URDF (body frame = link frame)")
