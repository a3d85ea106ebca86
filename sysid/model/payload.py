"""A rigid payload (tool, load) fixed to one link of a robot.

A payload is a rigid body attached to ``link``: its mass ``m`` [kg], centre of mass ``c``
[m] and rotational inertia ``I_c`` [kg·m²] about the COM, both in the link's frame (the
frame pinocchio and the URDF give the link). Rigidly attached, it adds its ten standard
parameters (pinocchio's order, about the link origin)::

    φ = [m, m·cx, m·cy, m·cz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz],   I_o = I_c + m (|c|²𝟙 − c cᵀ)

to those of the link, so the joint torque it causes is the link's ten regressor columns
times φ. :func:`parse_payload` reads the ``MASS@LINK[:CX,CY,CZ]`` form of the CLI (a solid
sphere of radius :data:`DEFAULT_RADIUS` about the COM: a point mass is not a physically
consistent body); :func:`payload_link` describes the payload as a fixed child link, the
form both the URDF and the MJCF exporter write.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from sysid.errors import InputError

__all__ = ["DEFAULT_RADIUS", "Payload", "PayloadLink", "parse_payload", "payload_link"]

#: Radius [m] of the solid sphere a payload given only by mass and COM is taken to be.
DEFAULT_RADIUS: float = 0.03


@dataclass(frozen=True)
class Payload:
    """A rigid load fixed to a link.

    Attributes:
        link: name of the link it is attached to.
        mass: [kg], > 0.
        com: (3,) centre of mass in the link frame [m].
        inertia: (3, 3) rotational inertia about the COM, link axes [kg·m²], symmetric
            positive semi-definite with the triangle inequalities (a real body).
    """

    link: str
    mass: float
    com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    inertia: np.ndarray | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.link, str) or not self.link:
            raise InputError(f"payload link: expected a link name, got {self.link!r}")
        if not (math.isfinite(self.mass) and self.mass > 0):
            raise InputError(f"payload mass: expected > 0 kg, got {self.mass!r}; give e.g. 1.0@{self.link}")
        com = np.array(self.com, dtype=float).reshape(-1)
        if com.shape != (3,) or not np.isfinite(com).all():
            raise InputError(f"payload com: expected 3 finite coordinates [m], got {self.com!r}")
        inertia = (np.eye(3) * 0.4 * self.mass * DEFAULT_RADIUS**2 if self.inertia is None
                   else np.array(self.inertia, dtype=float))
        if inertia.shape != (3, 3) or not np.isfinite(inertia).all() or np.max(np.abs(inertia - inertia.T)) > 1e-12:
            raise InputError(f"payload inertia: expected a symmetric 3x3 matrix [kg·m²], got {inertia.tolist()}")
        p = np.linalg.eigvalsh(inertia)
        tol = 1e-9 * max(p[-1], 1e-300)
        if p[0] < -tol or p[0] + p[1] < p[2] - tol:
            raise InputError(f"payload inertia: principal moments {p.tolist()} violate the triangle inequality; "
                             "no rigid body has them")
        for key, value in (("com", com), ("inertia", inertia)):
            value.setflags(write=False)
            object.__setattr__(self, key, value)
        object.__setattr__(self, "mass", float(self.mass))

    def phi(self) -> np.ndarray:
        """(10,) standard parameters about the link origin, pinocchio's order (SI)."""
        m, c = self.mass, self.com
        i_o = self.inertia + m * (float(c @ c) * np.eye(3) - np.outer(c, c))
        return np.array([m, *(m * c), i_o[0, 0], i_o[0, 1], i_o[1, 1], i_o[0, 2], i_o[1, 2], i_o[2, 2]])

    @classmethod
    def from_phi(cls, link: str, phi: np.ndarray) -> Payload:
        """The payload whose standard parameters (10,) about the link origin are ``phi``.

        Raises:
            InputError: a non-positive mass.
        """
        phi = np.asarray(phi, dtype=float)
        m = float(phi[0])
        if not m > 0:
            raise InputError(f"payload on {link}: mass {m:g} kg is not positive; fit with the consistency constraint")
        c = phi[1:4] / m
        i_o = np.array([[phi[4], phi[5], phi[7]], [phi[5], phi[6], phi[8]], [phi[7], phi[8], phi[9]]])
        return cls(link, m, c, i_o - m * (float(c @ c) * np.eye(3) - np.outer(c, c)))

    def to_dict(self) -> dict:
        """JSON-friendly form: ``link``, ``mass``, ``com``, ``inertia`` (about the COM, 3x3)."""
        return {"link": self.link, "mass": self.mass, "com": self.com.tolist(), "inertia": self.inertia.tolist()}


def parse_payload(text: str) -> Payload:
    """A payload from the CLI form ``MASS@LINK[:CX,CY,CZ]`` (kg, m; a sphere of DEFAULT_RADIUS).

    Raises:
        InputError: malformed text.
    """
    hint = "give MASS@LINK[:CX,CY,CZ], e.g. --payload 1.0@l_link4:0,0,0.05 (kg, m in the link frame)"
    if not isinstance(text, str) or "@" not in text:
        raise InputError(f"--payload {text!r}: no '@'; {hint}")
    mass_text, rest = text.split("@", 1)
    link, _, com_text = rest.partition(":")
    try:
        mass = float(mass_text)
        com = [float(v) for v in com_text.split(",")] if com_text else [0.0, 0.0, 0.0]
    except ValueError:
        raise InputError(f"--payload {text!r}: mass or COM is not a number; {hint}") from None
    if len(com) != 3:
        raise InputError(f"--payload {text!r}: COM needs 3 coordinates, got {len(com)}; {hint}")
    if not link:
        raise InputError(f"--payload {text!r}: no link name after '@'; {hint}")
    return Payload(link, mass, np.array(com))


@dataclass(frozen=True)
class PayloadLink:
    """A payload as a fixed child link, the form URDF (``<link>`` + fixed ``<joint>``) and MJCF
    (a ``<body>`` with an ``<inertial>``) both write.

    Attributes:
        name: the new link's name; joint_name: the fixed joint's name.
        parent: the link it hangs from.
        mass: [kg]; com: (3,) COM in the parent link frame [m] (the new link's origin is
            the parent's origin, its inertial frame at the COM);
        inertia: (3, 3) about the COM, parent link axes [kg·m²];
        principal_moments: (3,) eigenvalues of ``inertia``; principal_axes: (3, 3) rotation
            whose columns are the principal axes (MJCF's ``diaginertia`` + ``quat``).
    """

    name: str
    joint_name: str
    parent: str
    mass: float
    com: np.ndarray
    inertia: np.ndarray
    principal_moments: np.ndarray
    principal_axes: np.ndarray

    def urdf_elements(self) -> tuple[str, str]:
        """(``<link>`` XML, ``<joint>`` XML) text for a URDF."""
        f = lambda v: repr(float(v) + 0.0)  # noqa: E731
        i = self.inertia
        link = (f'<link name="{self.name}"><inertial><origin xyz="{" ".join(map(f, self.com))}" rpy="0 0 0"/>'
                f'<mass value="{f(self.mass)}"/><inertia ixx="{f(i[0, 0])}" ixy="{f(i[0, 1])}" ixz="{f(i[0, 2])}" '
                f'iyy="{f(i[1, 1])}" iyz="{f(i[1, 2])}" izz="{f(i[2, 2])}"/></inertial></link>')
        joint = (f'<joint name="{self.joint_name}" type="fixed"><parent link="{self.parent}"/>'
                 f'<child link="{self.name}"/><origin xyz="0 0 0" rpy="0 0 0"/></joint>')
        return link, joint


def payload_link(payload: Payload, name: str | None = None) -> PayloadLink:
    """The fixed-link description of a payload (see :class:`PayloadLink`)."""
    moments, axes = np.linalg.eigh(payload.inertia)
    if np.linalg.det(axes) < 0:
        axes[:, 0] *= -1
    name = name or f"{payload.link}_payload"
    return PayloadLink(name, f"{name}_joint", payload.link, payload.mass, payload.com.copy(),
                       payload.inertia.copy(), moments, axes)
