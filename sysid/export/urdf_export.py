"""The identified robot as a URDF that pinocchio, MuJoCo and controllers load.

Starting from the robot's own URDF: every locked joint becomes a fixed joint at its lock
angle; the child link of each identified joint receives the identified inertia (which is the
composite of every link rigidly attached to it, as identified), and those other attached
links lose theirs. Links are written only when physical, moved strictly inside the cone and
friction projected to ≥ 0 (:mod:`sysid.export.engine_model`); a link on the fixed base whose
source inertia is not physical is dropped (it carries no dynamics on a fixed base, and
MuJoCo refuses even static bodies). Viscous and Coulomb friction go into each joint's
``<dynamics damping friction>``. A comment block names the provenance (robot, fit date,
inputs' sha256, RMSE) and what URDF cannot hold (armature, torque offset, the Coulomb
smoothing); params.json or the MJCF export carries those. A ``<mujoco><compiler>`` element
(ignored by URDF parsers that do not know it) tells MuJoCo to keep the written inertias
(``inertiafromgeom="false"``, no balancing), to read mesh paths as written and to skip visual
meshes. Mesh references are rewritten so the export loads from where it is written (absolute
paths, or copied beside it: :mod:`sysid.export.meshes`); a mesh that cannot be found is dropped
and named. Elements left empty (a ``<gazebo>`` block, a ``<collision>`` whose mesh was dropped)
are removed and the text is re-indented (no runs of blank lines).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin

from sysid.export.engine_model import EXPORT_MARGIN, EngineDynamics, engine_dynamics
from sysid.export.friction_export import export_values, not_exported
from sysid.export.meshes import MeshPlacer, MeshResolver
from sysid.model.plausibility import link_masses, nominal_line
from sysid.regressor.identified import IdentifiedModel
from sysid.model.xml_text import parse_xml

__all__ = ["identified_urdf", "write_identified_urdf", "provenance_lines", "urdf_inertia_ok"]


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


def urdf_inertia_ok(inertial: ET.Element) -> bool:
    """Whether a URDF ``<inertial>`` is physical: mass ≥ 0, principal moments ≥ 0, triangle
    inequality (relative round-off 1e-12)."""
    try:
        mass = float(inertial.find("mass").get("value"))
        i = inertial.find("inertia")
        v = {k: float(i.get(k, 0.0)) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
    except (AttributeError, TypeError, ValueError):
        return False
    tensor = np.array([[v["ixx"], v["ixy"], v["ixz"]], [v["ixy"], v["iyy"], v["iyz"]], [v["ixz"], v["iyz"], v["izz"]]])
    moments = np.linalg.eigvalsh(tensor)
    scale = float(np.sum(np.abs(moments)))
    return mass >= 0 and moments[0] >= -1e-12 * scale and moments[0] + moments[1] >= moments[2] - 1e-12 * scale


def provenance_lines(params: IdentifiedModel, dynamics: EngineDynamics) -> list[str]:
    """The comment block of an exported model: provenance and what the format leaves out."""
    fit = params.fit
    created = params.created or "unknown (params file written before dates were kept)"
    lines = [f"identified by sysid: robot {params.robot_name} ({params.robot_source or ''}), joints {list(params.joints)}",
             f"fit date {created}, "
             f"consistency {fit.get('consistency_mode', '?')}, solver {fit.get('solver', {}).get('name', '?')} "
             f"({fit.get('solver', {}).get('status', '?')})"]
    for entry in fit.get("inputs", []):
        lines.append(f"input {entry.get('path')} sha256 {entry.get('sha256')}")
    train = fit.get("train", {})
    if "rmse_total" in train:
        lines.append(f"training RMSE {train['rmse_total']:.6g} N.m")
    for entry in fit.get("validation", []):
        lines.append(f"validation {entry.get('dataset')} RMSE {entry.get('rmse_total', float('nan')):.6g} N.m")
    links = list(params.links)
    standard = params.standard
    lines.append(nominal_line(links, link_masses(links, standard.names, standard.nominal)))
    lines.append(f"every identified link is inside the physical cone with margin {EXPORT_MARGIN:g}: "
                 "B + C - A >= margin (A + B + C) for its principal moments")
    if dynamics.projected:
        lines.append(f"projected before writing: {list(dynamics.projected)}, torque change <= "
                     f"{dynamics.projection_cost:.3g} N.m")
    if dynamics.inconsistent:
        lines.append(f"NOT PHYSICAL, written as identified on request: {list(dynamics.inconsistent)}")
    return lines


def _not_held(params: IdentifiedModel, dynamics: EngineDynamics) -> list[str]:
    eps = params.coulomb_eps
    arm = ", ".join(f"{j} {a:.6g}" for j, a in zip(params.joints, dynamics.armature))
    lines = [f"URDF cannot hold the armature (reflected rotor inertia, kg.m2, add it to the mass matrix diagonal): {arm}",
             f"friction is tau_f = damping * dq + friction * tanh(dq / {eps:g} rad/s); engines read <dynamics friction> "
             "as their own dry friction"]
    lines += not_exported("urdf", dynamics.friction)
    lines.append("all of it is in params.json; the MJCF export (sysid export, format mjcf) holds the armature")
    return lines


def _mujoco_block(root: ET.Element) -> None:
    block = root.find("mujoco")
    if block is None:
        block = ET.SubElement(root, "mujoco")
    compiler = block.find("compiler")
    if compiler is None:
        compiler = ET.SubElement(block, "compiler")
    compiler.attrib.update({"inertiafromgeom": "false", "balanceinertia": "false", "strippath": "false",
                            "discardvisual": "true"})


#: Container elements removed when nothing is left in them.
EMPTY_REMOVED: tuple[str, ...] = ("gazebo", "transmission", "collision", "visual", "geometry", "mujoco")


def _place_meshes(root: ET.Element, placer: MeshPlacer) -> None:
    """Rewrite every ``<mesh filename>`` through ``placer``; drop the element holding a mesh it cannot place."""
    for link in root.iter("link"):
        for kind in ("collision", "visual"):
            for element in link.findall(kind):
                for mesh in element.iter("mesh"):
                    placed = placer.place(mesh.get("filename", ""), f"{link.get('name')} {kind}")
                    if placed is None:
                        link.remove(element)
                        break
                    mesh.set("filename", placed)


def _tidy(root: ET.Element) -> None:
    """Remove emptied container elements (:data:`EMPTY_REMOVED`) and re-indent: no runs of blank lines."""
    changed = True
    while changed:
        changed = False
        for parent in root.iter():
            for child in list(parent):
                if (isinstance(child.tag, str) and child.tag in EMPTY_REMOVED and len(child) == 0
                        and not (child.text or "").strip()):
                    parent.remove(child)
                    changed = True
    for element in root.iter():
        if element.text is not None and not element.text.strip():
            element.text = None
        if element.tail is not None and not element.tail.strip():
            element.tail = None
    ET.indent(root)


def identified_urdf(robot, params: IdentifiedModel, allow_inconsistent: bool = False,
                    placer: MeshPlacer | None = None) -> tuple[str, EngineDynamics]:
    """URDF text of the identified robot, and what was projected or refused.

    Args:
        robot: the :class:`sysid.model.RobotSpec` the parameters were fitted on.
        params: the identified parameters.
        allow_inconsistent: write non-physical links as identified (with a warning).
        placer: where the meshes go (default: absolute paths of the files found from the
            source URDF's folder, installed packages and ``ROS_PACKAGE_PATH``); its
            ``dropped`` lists the meshes left out.

    Raises:
        InputError: a link is not physical (see :func:`sysid.export.engine_model.engine_dynamics`).
    """
    dynamics = engine_dynamics(robot, params, allow_inconsistent)
    written = {link.link: link for link in dynamics.links}
    root = parse_xml(robot.urdf, robot.source or robot.name)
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
    dropped = []
    for link_name, link in links.items():
        owner = group(link_name)
        if owner is None:
            for element in link.findall("inertial"):
                if not urdf_inertia_ok(element):
                    link.remove(element)
                    dropped.append(link_name)
            continue
        for element in link.findall("inertial"):
            link.remove(element)
        if identified[owner] != link_name:
            continue
        body = written[link_name]
        inertial = ET.SubElement(link, "inertial")
        ET.SubElement(inertial, "origin", xyz=_fmt(body.com), rpy="0 0 0")
        ET.SubElement(inertial, "mass", value=repr(float(body.mass)))
        ET.SubElement(inertial, "inertia", **{key: repr(float(body.inertia[i, j]) + 0.0) for key, (i, j) in (
            ("ixx", (0, 0)), ("ixy", (0, 1)), ("ixz", (0, 2)), ("iyy", (1, 1)), ("iyz", (1, 2)), ("izz", (2, 2)))})
    for name in params.joints:
        joint = joints[name]
        for element in joint.findall("dynamics"):
            joint.remove(element)
        ET.SubElement(joint, "dynamics", **{key: repr(float(v)) for key, v in
                                            export_values("urdf", dynamics.friction[name]).items()})
    if placer is None:
        placer = MeshPlacer(MeshResolver.for_source(params.robot_source or ""), Path("identified.urdf"))
    _place_meshes(root, placer)
    _mujoco_block(root)
    lines = provenance_lines(params, dynamics) + _not_held(params, dynamics)
    if dropped:
        lines.append(f"dropped the source's non-physical inertia of fixed-base link(s) {dropped} (no dynamics on a "
                     "fixed base)")
    lines += [f"mesh dropped: {line}" for line in placer.dropped]
    _tidy(root)
    root.insert(0, ET.Comment("\n  " + "\n  ".join(line.replace("--", "- -") for line in lines) + "\n"))
    ET.indent(root)
    return ET.tostring(root, encoding="unicode"), dynamics


def write_identified_urdf(robot, params: IdentifiedModel, path: str | Path, allow_inconsistent: bool = False,
                          placer: MeshPlacer | None = None, force: bool = False) -> tuple[EngineDynamics, dict]:
    """Write :func:`identified_urdf` (a fitted payload merged as a fixed link) once MuJoCo and
    pinocchio load it (:func:`sysid.export.loadable.write_loadable`).

    Args:
        placer: where the meshes go (default: absolute paths, as :func:`identified_urdf`).
        force: write it even when MuJoCo or pinocchio refuse it.

    Returns:
        What was projected or allowed, and the load summary (engines, meshes dropped and copied).

    Raises:
        ModelError: MuJoCo or pinocchio do not load it and ``force`` is False (nothing written).
    """
    from sysid.export.loadable import write_loadable
    from sysid.export.payload_export import merged_urdf_of  # a fitted payload as a fixed link

    placer = placer or MeshPlacer(MeshResolver.for_source(params.robot_source or ""), Path(path))
    text, dynamics = identified_urdf(robot, params, allow_inconsistent, placer)
    loads = write_loadable(path, '<?xml version="1.0"?>\n' + merged_urdf_of(text, params) + "\n", "urdf", placer,
                           force)
    return dynamics, loads
