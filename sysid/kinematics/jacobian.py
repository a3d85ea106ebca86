"""The geometric Jacobian of a DH arm (seed 001, eq. 2.7–2.10).

For revolute joints, column i of the Jacobian maps q̇_i to the tool's linear and angular
velocity in the global frame::

    J_i = [ z_{i-1} × (p_e − p_{i-1}) ]      (J_P, eq. 2.7)
          [ z_{i-1}                  ]       (J_O, eq. 2.8)

with z_{i-1} the axis of joint i and p_{i-1} the origin of frame i−1 (eq. 2.10). The report
controls position only and uses J_P (its note after eq. 2.12); both halves are given here.
"""

from __future__ import annotations

import numpy as np

from sysid.kinematics.chain import ArmChain, end_effector_position, frame_origins_axes

__all__ = ["geometric_jacobian", "position_jacobian", "smallest_singular_value"]


def geometric_jacobian(chain: ArmChain, q: np.ndarray) -> np.ndarray:
    """Eq. 2.10: the (6, n) geometric Jacobian [J_P; J_O] at q, global frame.

    Args:
        chain: the arm.
        q: (n,) joint angles [rad].

    Returns:
        (6, n): rows 0–2 linear velocity per joint rate [m/rad], rows 3–5 angular [1].
    """
    q = chain.check_q(q)
    origins, axes = frame_origins_axes(chain, q)
    p_e = end_effector_position(chain, q)
    z = axes[:-1]  # z_0 .. z_{n-1}
    jp = np.cross(z, p_e - origins[:-1])
    return np.vstack([jp.T, z.T])


def position_jacobian(chain: ArmChain, q: np.ndarray) -> np.ndarray:
    """J_P of eq. 2.7: the (3, n) linear part of the geometric Jacobian [m/rad].

    Args:
        chain: the arm.
        q: (n,) joint angles [rad].
    """
    return geometric_jacobian(chain, q)[:3]


def smallest_singular_value(jacobian: np.ndarray) -> float:
    """Smallest singular value of a (3, n) or (6, n) Jacobian (zero at a singularity) [m/rad]."""
    return float(np.linalg.svd(np.asarray(jacobian, dtype=float), compute_uv=False)[-1])
