"""Is a robot description physical? Per link inertia and per joint friction of a URDF or MJCF.

A link is physical when some mass distribution has its mass, centre of mass and inertia:
mass ≥ 0, principal moments A, B, C ≥ 0 and the triangle inequalities ``B + C ≥ A`` (and
permutations) — equivalently its pseudo-inertia J = [[Σ, h], [hᵀ, m]] about the link frame
(Σ = ½tr(I)𝟙 − I, h = m·c) is positive semi-definite. A joint is physical when its damping,
dry friction and armature are ≥ 0. The check reads URDF inertials as written (no engine in
between) and MJCF through MuJoCo's compiler (its refusal is reported as the finding). Values
are judged with a relative round-off tolerance of ``ROUNDOFF`` of the link's scale.

The same criterion on a link's ten standard parameters ``[m, mx, my, mz, Ixx, Ixy, Iyy, Ixz,
Iyz, Izz]`` (inertia about the link origin, Wensing, Kim & Slotine 2017) is
:func:`pseudo_inertia` and :func:`link_consistency`: what the fit reports, the simulator's true
robot is drawn inside and the export checks before writing.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sysid.errors import ModelError
from sysid.model.xml_text import parse_xml, read_xml_text

__all__ = ["CONSISTENCY_RTOL", "ROUNDOFF", "LinkCheck", "LinkConsistency", "JointCheck", "ModelCheck", "check_model",
           "link_check", "link_consistency", "pseudo_inertia"]

#: Relative tolerance on principal moments, triangle inequalities and pseudo-inertia eigenvalues.
ROUNDOFF: float = 1e-12

#: A link is called consistent when the smallest eigenvalue of J is above minus this fraction of
#: the largest: positive semi-definite up to round-off. The boundary (a flat or thin body) is
#: physically realisable, and the LMI fit lands on it when the data pull outside the cone.
CONSISTENCY_RTOL: float = 1e-10


def pseudo_inertia(phi10: np.ndarray) -> np.ndarray:
    """(4, 4) pseudo-inertia ``J = [[Σ, h], [hᵀ, m]]`` (``Σ = ½ tr(I)·𝟙 − I``, ``h = m·c``) of one
    link's ``[m, mx, my, mz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz]`` (SI, inertia about the link origin)."""
    m, hx, hy, hz, ixx, ixy, iyy, ixz, iyz, izz = np.asarray(phi10, dtype=float)
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    sigma = 0.5 * np.trace(inertia) * np.eye(3) - inertia
    j = np.zeros((4, 4))
    j[:3, :3] = sigma
    j[:3, 3] = j[3, :3] = (hx, hy, hz)
    j[3, 3] = m
    return j


@dataclass(frozen=True)
class LinkConsistency:
    """Consistency of one link: the extreme eigenvalues of its pseudo-inertia."""

    link: str
    min_eigenvalue: float
    max_eigenvalue: float

    @property
    def consistent(self) -> bool:
        """Whether the pseudo-inertia is positive semi-definite (relative tolerance CONSISTENCY_RTOL)."""
        return self.max_eigenvalue > 0 and self.min_eigenvalue >= -CONSISTENCY_RTOL * self.max_eigenvalue


def link_consistency(links: tuple[str, ...], phi: np.ndarray) -> list[LinkConsistency]:
    """Per-link consistency of the first 10·len(links) entries of phi (10 standard parameters per link)."""
    out = []
    for k, link in enumerate(links):
        block = np.asarray(phi[10 * k: 10 * k + 10], dtype=float)
        if not np.all(np.isfinite(block)):  # NaN or null in a params file: not consistent, not an eigen-solver error
            out.append(LinkConsistency(link, math.nan, math.nan))
            continue
        eig = np.linalg.eigvalsh(pseudo_inertia(block))
        out.append(LinkConsistency(link, float(eig[0]), float(eig[-1])))
    return out


@dataclass(frozen=True)
class LinkCheck:
    """One link (body): mass [kg], COM [m] and principal moments [kg·m²] about it, the smallest
    relative triangle margin min (B + C − A)/(A + B + C), and the pseudo-inertia eigenvalues."""

    link: str
    mass: float
    com: tuple[float, float, float]
    principal_moments: tuple[float, float, float]
    triangle_margin: float
    pseudo_inertia_eigenvalues: tuple[float, float, float, float]
    problems: tuple[str, ...] = ()

    @property
    def physical(self) -> bool:
        """Whether nothing is wrong with the link."""
        return not self.problems

    def to_dict(self) -> dict:
        """JSON-friendly form."""
        return {"link": self.link, "mass": self.mass, "com": list(self.com),
                "principal_moments": list(self.principal_moments), "triangle_margin": self.triangle_margin,
                "pseudo_inertia_eigenvalues": list(self.pseudo_inertia_eigenvalues), "physical": self.physical,
                "problems": list(self.problems)}


@dataclass(frozen=True)
class JointCheck:
    """One movable joint: damping [N·m·s/rad], dry friction [N·m], armature [kg·m²] (None: the
    format cannot hold it)."""

    joint: str
    damping: float
    friction: float
    armature: float | None
    problems: tuple[str, ...] = ()

    def to_dict(self) -> dict:
        """JSON-friendly form."""
        return {"joint": self.joint, "damping": self.damping, "friction": self.friction, "armature": self.armature,
                "physical": not self.problems, "problems": list(self.problems)}


@dataclass(frozen=True)
class ModelCheck:
    """The check of one model file: format, links, joints, and an engine refusal if any."""

    model: str
    format: str
    links: tuple[LinkCheck, ...]
    joints: tuple[JointCheck, ...]
    refused: str | None = None
    massless: tuple[str, ...] = field(default_factory=tuple)

    @property
    def problems(self) -> list[str]:
        """Every finding, one line each (``link: what``)."""
        out = [] if self.refused is None else [f"MuJoCo refuses the model: {self.refused}"]
        out += [f"{c.link}: {p}" for c in self.links for p in c.problems]
        out += [f"{c.joint}: {p}" for c in self.joints for p in c.problems]
        return out

    @property
    def physical(self) -> bool:
        """Whether every link and joint is physical (and the engine loads it)."""
        return not self.problems

    def to_dict(self) -> dict:
        """JSON-friendly form."""
        return {"model": self.model, "format": self.format, "physical": self.physical, "problems": self.problems,
                "refused": self.refused, "links": [c.to_dict() for c in self.links],
                "joints": [c.to_dict() for c in self.joints], "massless_links": list(self.massless)}


def link_check(name: str, mass: float, com: np.ndarray, inertia: np.ndarray) -> LinkCheck:
    """Check one link.

    Args:
        name: link name.
        mass: [kg].
        com: (3,) centre of mass in the link frame [m].
        inertia: (3, 3) inertia about the centre of mass, link-frame axes [kg·m²].
    """
    inertia = 0.5 * (inertia + inertia.T)
    finite = all(math.isfinite(v) for v in (mass, *com, *inertia.ravel()))
    if finite:
        moments = np.linalg.eigvalsh(inertia)
        sigma = 0.5 * np.trace(inertia) * np.eye(3) - inertia + mass * np.outer(com, com)
        pseudo = np.block([[sigma, (mass * com)[:, None]], [(mass * com)[None, :], np.array([[mass]])]])
        eig = np.linalg.eigvalsh(pseudo)
    else:  # NaN or inf (mass="nan" in a URDF): reported as such, not an eigen-solver error
        moments, eig = np.full(3, math.nan), np.full(4, math.nan)
    scale = float(np.sum(np.abs(moments))) or 1.0
    a, b, c = moments
    margin = float(min(b + c - a, a + c - b, a + b - c) / scale)
    problems = []
    if not finite:
        problems.append("non-finite mass, COM or inertia")
    if mass < 0:
        problems.append(f"negative mass {mass:.6g} kg")
    if a < -ROUNDOFF * scale:
        problems.append(f"negative principal moment {a:.6g} kg·m²")
    if margin < -ROUNDOFF:
        problems.append(f"triangle inequality fails: B + C - A = {margin * scale:.3g} kg·m² "
                        f"({margin:.3g} of A + B + C)")
    return LinkCheck(name, float(mass), tuple(map(float, com)), tuple(map(float, moments)), margin,
                     tuple(map(float, eig)), tuple(problems))


def _joint_check(name: str, damping: float, friction: float, armature: float | None) -> JointCheck:
    problems = [f"negative {what} {value:.6g}" for what, value in (("damping", damping), ("friction", friction),
                                                                    ("armature", armature))
                if value is not None and value < 0]
    return JointCheck(name, float(damping), float(friction), armature, tuple(problems))


def _rpy_matrix(rpy: np.ndarray) -> np.ndarray:
    r, p, y = rpy
    rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    return rz @ ry @ rx


def _floats(text: str | None, count: int, where: str) -> np.ndarray:
    try:
        values = np.array([float(v) for v in (text or " ".join(["0"] * count)).split()])
    except ValueError:
        raise ModelError(f"{where}: expected {count} numbers, got {text!r}; fix the model file") from None
    if values.shape != (count,):
        raise ModelError(f"{where}: expected {count} numbers, got {text!r}; fix the model file")
    return values


def _check_urdf(root: ET.Element, label: str) -> ModelCheck:
    links, massless = [], []
    for link in root.findall("link"):
        name = link.get("name", "?")
        inertial = link.find("inertial")
        if inertial is None or inertial.find("mass") is None:
            massless.append(name)
            continue
        where = f"{label}: link {name}"
        mass = float(_floats(inertial.find("mass").get("value"), 1, where + " mass")[0])
        origin = inertial.find("origin")
        com = _floats(None if origin is None else origin.get("xyz"), 3, where + " origin xyz")
        rot = _rpy_matrix(_floats(None if origin is None else origin.get("rpy"), 3, where + " origin rpy"))
        i = inertial.find("inertia")
        v = {} if i is None else i.attrib
        get = {k: float(_floats(v.get(k, "0"), 1, f"{where} inertia {k}")[0])
               for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
        tensor = np.array([[get["ixx"], get["ixy"], get["ixz"]], [get["ixy"], get["iyy"], get["iyz"]],
                           [get["ixz"], get["iyz"], get["izz"]]])
        if mass == 0 and not np.any(tensor):
            massless.append(name)
            continue
        links.append(link_check(name, mass, com, rot @ tensor @ rot.T))
    joints = []
    for joint in root.findall("joint"):
        if joint.get("type") in ("fixed", "floating", "planar", None):
            continue
        dyn = joint.find("dynamics")
        damping = float(dyn.get("damping", 0.0)) if dyn is not None else 0.0
        friction = float(dyn.get("friction", 0.0)) if dyn is not None else 0.0
        joints.append(_joint_check(joint.get("name", "?"), damping, friction, None))
    return ModelCheck(label, "urdf", tuple(links), tuple(joints), massless=tuple(massless))


def _check_mjcf(path: Path | None, text: str, label: str) -> ModelCheck:
    try:
        import mujoco
    except ImportError:
        raise ModelError(f"{label}: checking an MJCF needs MuJoCo (pip install mujoco)") from None
    from sysid.quiet import log_file_kept_out

    try:
        with log_file_kept_out() as logged:  # MuJoCo's warnings: not a MUJOCO_LOG.TXT in the user's folder
            mj = mujoco.MjModel.from_xml_path(str(path)) if path is not None else mujoco.MjModel.from_xml_string(text)
    except Exception as exc:  # MuJoCo's compiler error, multi-line
        return ModelCheck(label, "mjcf", (), (), refused=" ".join(str(exc).split()))
    if logged:
        import warnings

        warnings.warn(f"{label}: MuJoCo warned: {' '.join(' '.join(logged).split())[:200]}", stacklevel=2)
    links, massless = [], []
    for b in range(1, mj.nbody):
        name = mj.body(b).name or f"body{b}"
        if mj.body_mass[b] == 0 and not np.any(mj.body_inertia[b]):
            massless.append(name)
            continue
        quat = mj.body_iquat[b]
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, quat)
        rot = rot.reshape(3, 3)
        links.append(link_check(name, float(mj.body_mass[b]), np.array(mj.body_ipos[b]),
                                rot @ np.diag(mj.body_inertia[b]) @ rot.T))
    joints = []
    for j in range(mj.njnt):
        if int(mj.jnt_type[j]) in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)):
            dof = mj.jnt_dofadr[j]
            joints.append(_joint_check(mj.joint(j).name or f"joint{j}", float(mj.dof_damping[dof]),
                                       float(mj.dof_frictionloss[dof]), float(mj.dof_armature[dof])))
    return ModelCheck(label, "mjcf", tuple(links), tuple(joints), massless=tuple(massless))


def check_model(model: str | Path) -> ModelCheck:
    """Check a URDF or MJCF file, or a bundled robot by name.

    Raises:
        ModelError: missing or unreadable file, not XML, neither URDF nor MJCF.
    """
    label = str(model)
    path = Path(model)
    if not path.is_file():
        from sysid.model.bundled import bundled_names

        if label in bundled_names():
            from sysid.model.registry import load_robot

            return _check_urdf(parse_xml(load_robot(label).urdf, label), f"bundled:{label}")
        raise ModelError(f"{model}: no such file or bundled robot; give a URDF or MJCF path or one of "
                         f"{', '.join(bundled_names())}")
    if path.suffix.lower() in (".json", ".yaml", ".yml"):  # identified parameters: exported to a model first
        raise ModelError(f"{path}: a parameters file, not a model; check takes a URDF or MJCF: export it first, e.g. "
                         f"sysid export {path} --format urdf -o identified.urdf, then sysid check identified.urdf")
    root = parse_xml(read_xml_text(path, "model"), str(path))  # a regular file, no entities; errors in one line
    if root.tag == "robot":
        from sysid.model.urdf_checks import check_inertials

        check_inertials(path.read_text(encoding="utf-8", errors="replace"), label)  # a NaN mass: one line
        return _check_urdf(root, label)
    if root.tag == "mujoco":
        return _check_mjcf(path, "", label)
    raise ModelError(f"{path}: root element <{root.tag}> is neither <robot> (URDF) nor <mujoco> (MJCF)")
