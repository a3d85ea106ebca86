"""The identified robot as a MuJoCo model (MJCF).

One body per identified joint, placed as in the robot's reduced pinocchio model (locked joints
fixed at their angles and their links merged into the identified link): the body frame is
the joint frame, ``<inertial>`` holds the identified composite inertia (projected strictly
inside the physical cone, :mod:`sysid.export.engine_model`), the joint holds ``armature``
(reflected rotor inertia, known or identified), ``damping`` (viscous fv), ``frictionloss``
(Coulomb fc) and ``range`` (the limits the fit used), and each joint gets a torque motor whose
``ctrlrange`` is the current limit × N·K. Geometry (boxes, cylinders, spheres and meshes in
STL/OBJ) is taken from the URDF's links, visual geoms in group 1 without contacts.

MuJoCo's friction is not sysid's: ``frictionloss`` is a dry-friction constraint (soft, set by
``solreffriction``) where sysid fits fc·tanh(q̇/ε); a torque offset and any other friction term
have no MJCF element. A payload fitted with ``sysid fit --payload`` is its own body fixed to its
link (inertial at its COM along its principal axes). The file's comment block and :func:`identified_mjcf`'s summary name them.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin

from sysid.errors import InputError
from sysid.export.engine_model import EngineDynamics, engine_dynamics
from sysid.export.friction_export import export_values, not_exported
from sysid.export.meshes import MeshPlacer, MeshResolver
from sysid.regressor.identified import IdentifiedModel
from sysid.export.payload_export import payload_from_params
from sysid.export.urdf_export import provenance_lines
from sysid.model.drives import torque_from_current
from sysid.model.payload import PayloadLink, payload_link
from sysid.model.xml_text import parse_xml

__all__ = ["identified_mjcf", "write_identified_mjcf", "not_expressible", "joint_dynamics_attributes", "fmt"]

_AXES = {"RX": (1, 0, 0), "RY": (0, 1, 0), "RZ": (0, 0, 1), "PX": (1, 0, 0), "PY": (0, 1, 0), "PZ": (0, 0, 1)}


def fmt(values) -> str:
    """Space-separated shortest round-trip floats."""
    return " ".join(repr(float(v) + 0.0) for v in np.atleast_1d(values))


def _pose(placement: pin.SE3) -> dict[str, str]:
    q = pin.Quaternion(placement.rotation)
    return {"pos": fmt(placement.translation), "quat": fmt([q.w, q.x, q.y, q.z])}


def not_expressible(params: IdentifiedModel, dynamics: EngineDynamics) -> list[str]:
    """The identified friction and motor terms MuJoCo cannot express, one line each."""
    eps = params.coulomb_eps
    out = []
    if any(t.get("fc", 0.0) for t in dynamics.friction.values()):
        out.append(f"Coulomb friction: sysid fits fc*tanh(dq/{eps:g} rad/s); MuJoCo's frictionloss is a dry-friction "
                   "constraint (soft, solreffriction), equal only once |dq| >> eps")
    return out + not_exported("mjcf", dynamics.friction)


def joint_dynamics_attributes(params: IdentifiedModel, dynamics: EngineDynamics, robot) -> dict[str, dict]:
    """Per identified joint the MJCF joint attributes (armature, damping, frictionloss, range)
    and the motor's ctrlrange (None when the current limit is unknown)."""
    lim = robot.limit_arrays()
    out = {}
    for k, joint in enumerate(params.joints):
        attrs = {"armature": fmt(dynamics.armature[k])}  # known + identified (the table's Ia is part of it)
        attrs.update({key: fmt(v) for key, v in export_values("mjcf", dynamics.friction[joint]).items()
                      if key != "armature"})
        if math.isfinite(lim["lower"][k]) and math.isfinite(lim["upper"][k]):
            attrs["range"] = fmt([lim["lower"][k], lim["upper"][k]])
            attrs["limited"] = "true"
        motor = params.motors.get(joint) or {}
        current = motor.get("current_limit")
        ctrl = None
        if current is not None and motor.get("gear_ratio") and motor.get("torque_constant"):
            ctrl = float(torque_from_current(float(current), float(motor["gear_ratio"]) * float(motor["torque_constant"])))
        out[joint] = {"joint": attrs, "ctrl": ctrl}
    return out


def _geometry(link: ET.Element, placement: pin.SE3, placer: MeshPlacer, assets: ET.Element,
              skipped: list[str]) -> list[ET.Element]:
    """MJCF geoms of a URDF link's collision and visual elements, in the body frame."""
    from sysid.export.urdf_export import _origin  # same origin parsing

    out = []
    for kind in ("collision", "visual"):
        for index, element in enumerate(link.findall(kind)):
            shape = element.find("geometry")
            if shape is None or len(shape) == 0:
                continue
            shape = shape[0]
            pose = placement * _origin(element)
            attrs = {"name": f"{link.get('name')}_{kind}_{index}", **_pose(pose)}
            if kind == "visual":
                attrs.update(group="1", contype="0", conaffinity="0")
            if shape.tag == "box":
                size = np.array([float(v) for v in shape.get("size", "0 0 0").split()])
                attrs.update(type="box", size=fmt(size / 2))
            elif shape.tag == "cylinder":
                attrs.update(type="cylinder", size=fmt([float(shape.get("radius")), float(shape.get("length")) / 2]))
            elif shape.tag == "sphere":
                attrs.update(type="sphere", size=fmt(float(shape.get("radius"))))
            elif shape.tag == "mesh":
                uri = shape.get("filename", "")
                placed = placer.place(uri, f"{link.get('name')} {kind}", mujoco_only=True)
                if placed is None:  # the placer says why (missing or unreadable)
                    skipped.append(f"{link.get('name')} {kind} mesh {uri}")
                    continue
                mesh_name = f"mesh_{len(assets)}"
                mesh_attrs = {"name": mesh_name, "file": placed}
                if shape.get("scale"):
                    mesh_attrs["scale"] = shape.get("scale")
                ET.SubElement(assets, "mesh", **mesh_attrs)
                attrs.update(type="mesh", mesh=mesh_name)
            else:
                skipped.append(f"{link.get('name')} {kind} {shape.tag}")
                continue
            out.append(ET.Element("geom", **attrs))
    return out


def _payload_body(model, bodies: dict, link: PayloadLink) -> None:
    """Append a payload's body (inertial at its COM, principal axes) under the body of its link.

    Raises:
        InputError: the payload's link is not a body of the exported model.
    """
    if not model.existFrame(link.parent):
        raise InputError(f"payload: link {link.parent!r} is not in the exported model; fit the payload on this robot")
    frame = model.frames[model.getFrameId(link.parent)]
    body = ET.SubElement(bodies[frame.parentJoint], "body", name=link.name, **_pose(frame.placement))
    axes = pin.Quaternion(link.principal_axes)
    ET.SubElement(body, "inertial", pos=fmt(link.com), mass=fmt(link.mass),
                  diaginertia=fmt(link.principal_moments), quat=fmt([axes.w, axes.x, axes.y, axes.z]))


def identified_mjcf(robot, params: IdentifiedModel, allow_inconsistent: bool = False,
                    placer: MeshPlacer | None = None) -> tuple[str, dict]:
    """MJCF text of the identified robot and a summary (projection, skipped geometry, what
    MuJoCo cannot express).

    Args:
        robot: the :class:`sysid.model.RobotSpec` of the fit (``params.robot_spec()``).
        params: the identified parameters.
        allow_inconsistent: write non-physical links as identified (MuJoCo will refuse them).
        placer: where the meshes go (default: absolute paths of the files found).

    Raises:
        InputError: a link is not physical (see :func:`sysid.export.engine_model.engine_dynamics`).
    """
    dynamics = engine_dynamics(robot, params, allow_inconsistent)
    model = robot.model
    attrs = joint_dynamics_attributes(params, dynamics, robot)
    root = ET.Element("mujoco", model=str(params.robot_name))
    ET.SubElement(root, "compiler", angle="radian", inertiafromgeom="false", autolimits="true")
    ET.SubElement(root, "option", gravity=fmt(model.gravity.linear))
    assets = ET.SubElement(root, "asset")
    world = ET.SubElement(root, "worldbody")
    urdf = parse_xml(robot.urdf, robot.source or robot.name)
    urdf_links = {link.get("name"): link for link in urdf.findall("link")}
    placer = placer or MeshPlacer(MeshResolver.for_source(params.robot_source or ""), Path("identified.xml"))
    skipped: list[str] = []
    bodies = {0: world}
    by_joint = {name: k for k, name in enumerate(params.joints)}
    for jid in range(1, model.njoints):
        name = model.names[jid]
        k = by_joint[name]
        body = ET.SubElement(bodies[model.parents[jid]], "body", name=params.links[k],
                             **_pose(model.jointPlacements[jid]))
        bodies[jid] = body
        link = dynamics.links[k]
        ET.SubElement(body, "inertial", pos=fmt(link.com), mass=fmt(link.mass), fullinertia=fmt(
            [link.inertia[0, 0], link.inertia[1, 1], link.inertia[2, 2], link.inertia[0, 1], link.inertia[0, 2],
             link.inertia[1, 2]]))
        short = model.joints[jid].shortname().removeprefix("JointModel")
        kind = "slide" if short.startswith("P") else "hinge"
        axis = _AXES.get(short) or tuple(model.joints[jid].extract().axis)
        ET.SubElement(body, "joint", name=name, type=kind, axis=fmt(axis), **attrs[name]["joint"])
    for frame in model.frames:
        if frame.type == pin.FrameType.BODY and frame.name in urdf_links:
            for geom in _geometry(urdf_links[frame.name], frame.placement, placer, assets, skipped):
                bodies[frame.parentJoint].append(geom)
    payload = payload_from_params(params)
    if payload is not None:  # a fitted load as its own body, fixed to its link
        _payload_body(model, bodies, payload_link(payload))
    if len(assets) == 0:
        root.remove(assets)
    actuators = ET.SubElement(root, "actuator")
    for name in params.joints:
        motor = {"name": f"{name}_motor", "joint": name, "gear": "1"}
        if attrs[name]["ctrl"] is not None:
            motor.update(ctrlrange=fmt([-attrs[name]["ctrl"], attrs[name]["ctrl"]]), ctrllimited="true")
        ET.SubElement(actuators, "motor", **motor)
    missing_ctrl = [j for j in params.joints if attrs[j]["ctrl"] is None]
    lines = provenance_lines(params, dynamics)
    lines.append("actuators: torque motors (ctrl in N.m), ctrlrange = current limit * gear ratio * torque constant"
                 + (f"; unlimited for {missing_ctrl} (no current limit known)" if missing_ctrl else ""))
    unexpressed = not_expressible(params, dynamics)
    lines += [f"not expressible in MuJoCo: {line}" for line in unexpressed]
    if skipped:
        lines.append(f"geometry left out: {skipped}")
    root.insert(0, ET.Comment("\n  " + "\n  ".join(line.replace("--", "- -") for line in lines) + "\n"))
    ET.indent(root)
    summary = {**dynamics.summary(), "not_expressible": unexpressed, "skipped_geometry": skipped,
               "warnings": list(dynamics.warnings)}
    return ET.tostring(root, encoding="unicode"), summary


def write_identified_mjcf(robot, params: IdentifiedModel, path: str | Path, allow_inconsistent: bool = False,
                          placer: MeshPlacer | None = None, force: bool = False) -> dict:
    """Write :func:`identified_mjcf` once MuJoCo loads it (:func:`sysid.export.loadable.write_loadable`).

    Returns:
        Its summary, with the load summary (engine, meshes dropped and copied).

    Raises:
        ModelError: MuJoCo does not load it and ``force`` is False (nothing written).
    """
    from sysid.export.loadable import write_loadable

    placer = placer or MeshPlacer(MeshResolver.for_source(params.robot_source or ""), Path(path))
    text, summary = identified_mjcf(robot, params, allow_inconsistent, placer)
    return {**summary, **write_loadable(path, text + "\n", "mjcf", placer, force)}
