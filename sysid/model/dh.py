"""Standard Denavit–Hartenberg chains, turned into URDF that pinocchio loads.

Seed 001 describes its arms by standard DH rows ``(a, alpha, d, theta_initial)`` with the
homogeneous transform of its eq. 2.2::

    A_i = Rz(theta_i) · Tz(d_i) · Tx(a_i) · Rx(alpha_i)

Joint i turns about z_{i-1}; its variable is ``q_i = theta_i - theta_initial_i``, so ``q = 0``
is the table's initial configuration. In the URDF built here, the link of joint i is the
frame ``J_i = F_{i-1} · Rz(theta_initial_i + q_i)`` and the DH frame F_i is the fixed frame
``J_i · Tz(d_i) Tx(a_i) Rx(alpha_i)``; the chain's base F_0 sits in the robot's base frame
at a given pose (eq. 2.13 for the right arm).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from sysid.errors import ModelError

__all__ = ["DHRow", "DHLink", "dh_transform", "dh_chain_fk", "dh_chain_urdf"]


@dataclass(frozen=True)
class DHRow:
    """One standard DH row: a [m], alpha [rad], d [m], theta_initial [rad]."""

    a: float
    alpha: float
    d: float
    theta_initial: float = 0.0

    def __post_init__(self) -> None:
        if not all(math.isfinite(v) for v in (self.a, self.alpha, self.d, self.theta_initial)):
            raise ModelError(f"DH row {self} has a non-finite entry; give finite numbers")


@dataclass(frozen=True)
class DHLink:
    """Mass model of the link of one DH joint (the body between J_i and F_i).

    The link is a solid cylinder of ``radius`` along the segment from the joint frame J_i to
    the DH frame F_i, its centre of mass at ``com_fraction`` of that segment (a zero-length
    segment makes it a sphere of that radius at J_i).

    Attributes:
        mass: [kg] (> 0).
        com_fraction: position of the centre of mass along the segment, 0..1.
        radius: [m] (> 0).
    """

    mass: float
    com_fraction: float
    radius: float

    def __post_init__(self) -> None:
        if not (self.mass > 0 and 0.0 <= self.com_fraction <= 1.0 and self.radius > 0):
            raise ModelError(f"DH link {self}: need mass > 0, 0 <= com_fraction <= 1, radius > 0")


def dh_transform(row: DHRow, q: float) -> np.ndarray:
    """Eq. 2.2: the (4, 4) homogeneous transform F_{i-1} -> F_i for joint variable q [rad]."""
    th = row.theta_initial + q
    ct, st = math.cos(th), math.sin(th)
    ca, sa = math.cos(row.alpha), math.sin(row.alpha)
    return np.array([
        [ct, -st * ca, st * sa, row.a * ct],
        [st, ct * ca, -ct * sa, row.a * st],
        [0.0, sa, ca, row.d],
        [0.0, 0.0, 0.0, 1.0],
    ])


def dh_chain_fk(rows: Sequence[DHRow], q: Sequence[float], base: np.ndarray | None = None) -> list[np.ndarray]:
    """Eq. 2.3: the frames F_1..F_n as (4, 4) transforms in the base frame.

    Args:
        rows: the DH table.
        q: joint variables [rad], one per row.
        base: (4, 4) pose of F_0 in the base frame (identity when None).
    """
    if len(rows) != len(q):
        raise ModelError(f"DH chain has {len(rows)} rows but {len(q)} joint values were given")
    frame = np.eye(4) if base is None else np.asarray(base, dtype=float)
    out = []
    for row, qi in zip(rows, q):
        frame = frame @ dh_transform(row, float(qi))
        out.append(frame)
    return out


def _origin(transform: np.ndarray) -> str:
    xyz = " ".join(f"{v:.17g}" for v in transform[:3, 3] + 0.0)
    rpy = " ".join(f"{v:.17g}" for v in pin.rpy.matrixToRpy(transform[:3, :3]) + 0.0)
    return f'<origin xyz="{xyz}" rpy="{rpy}"/>'


def _static(row: DHRow) -> np.ndarray:
    """Tz(d) Tx(a) Rx(alpha): J_i -> F_i."""
    return dh_transform(DHRow(row.a, row.alpha, row.d, 0.0), 0.0)


def _inertial(link: DHLink, row: DHRow) -> str:
    segment = np.array([row.a, 0.0, row.d])  # J_i -> F_i origin, in J_i coordinates
    length = float(np.linalg.norm(segment))
    m, r = link.mass, link.radius
    if length < 1e-9:
        axis = np.array([0.0, 0.0, 1.0])
        principal = np.full(3, 0.4 * m * r * r)
    else:
        axis = segment / length
        side = m * (3 * r * r + length * length) / 12.0
        principal = np.array([side, side, 0.5 * m * r * r])
    # rotation whose z column is the cylinder axis
    helper = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, axis)
    x /= np.linalg.norm(x)
    rot = np.column_stack([x, np.cross(axis, x), axis])
    inertia = rot @ np.diag(principal) @ rot.T
    com = link.com_fraction * segment
    i = inertia
    return (
        f'<inertial><origin xyz="{com[0]:.17g} {com[1]:.17g} {com[2]:.17g}" rpy="0 0 0"/>'
        f'<mass value="{m:.17g}"/>'
        f'<inertia ixx="{i[0, 0]:.17g}" ixy="{i[0, 1]:.17g}" ixz="{i[0, 2]:.17g}" '
        f'iyy="{i[1, 1]:.17g}" iyz="{i[1, 2]:.17g}" izz="{i[2, 2]:.17g}"/></inertial>'
    )


def dh_chain_urdf(
    prefix: str,
    parent: str,
    base: np.ndarray,
    rows: Sequence[DHRow],
    links: Sequence[DHLink],
    limits: Sequence[tuple[float, float, float, float]],
) -> str:
    """URDF elements (joints and links, no <robot> wrapper) of one DH chain.

    Joints are named ``{prefix}joint{i}``, links ``{prefix}link{i}``, and a fixed frame
    ``{prefix}ee`` sits at F_n (the end effector, p_4 = 0 of eq. 2.4).

    Args:
        prefix: name prefix, e.g. ``"r_"``.
        parent: name of the existing link the chain hangs from.
        base: (4, 4) pose of F_0 in ``parent``.
        rows: the DH table, one row per joint.
        links: the mass model of each joint's link.
        limits: per joint (lower [rad], upper [rad], velocity [rad/s], effort [N·m]).
    """
    if not (len(rows) == len(links) == len(limits)):
        raise ModelError(f"DH chain {prefix!r}: {len(rows)} rows, {len(links)} links, {len(limits)} limits")
    parts = []
    placement = np.asarray(base, dtype=float)
    previous = parent
    for k, (row, link, (lo, hi, vel, eff)) in enumerate(zip(rows, links, limits), start=1):
        joint_frame = placement @ dh_transform(DHRow(0.0, 0.0, 0.0, row.theta_initial), 0.0)
        name = f"{prefix}link{k}"
        parts.append(
            f'<joint name="{prefix}joint{k}" type="revolute"><parent link="{previous}"/>'
            f'<child link="{name}"/>{_origin(joint_frame)}<axis xyz="0 0 1"/>'
            f'<limit lower="{lo:.17g}" upper="{hi:.17g}" velocity="{vel:.17g}" effort="{eff:.17g}"/></joint>'
        )
        parts.append(f'<link name="{name}">{_inertial(link, row)}</link>')
        placement = _static(row)
        previous = name
    parts.append(
        f'<joint name="{prefix}ee_joint" type="fixed"><parent link="{previous}"/><child link="{prefix}ee"/>'
        f"{_origin(placement)}</joint>"
    )
    parts.append(f'<link name="{prefix}ee"/>')
    return "\n".join(parts)
