"""Models of the person in a physical interaction: the external torque they apply.

Two couplings, both spring–dampers with an intent:

* :class:`HandCoupling` — a hand holding the robot's hand (handshake) or forearm (the α
  experiment): per joint, ``τ_ext = k (θ_h(t) − q) + d (θ̇_h(t) − q̇)`` on the joints the hand
  moves, where θ_h is where the person wants the joint to be (moving up and down, lowering the
  hand). Joint space is enough for these single-contact gestures.
* :class:`BodyContact` — a body between the arms (hug): an ellipse in the horizontal plane
  (width along y, depth along x, centred in front of the robot). Points along each forearm that
  enter it are pushed out sideways, one-sided (it pushes, never pulls):
  ``F_y = ±(k·δ + d·max(0, −δ̇))``, mapped to joints by the points' Jacobians, ``τ_ext = J_yᵀ F_y``.

Both return τ_ext with DESIGN.md's sign (the torque the person applies, positive along the
joint axis) from the TRUE state of the simulated robot.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from sysid.errors import InputError

__all__ = ["HandCoupling", "BodyContact"]


@dataclass(frozen=True)
class HandCoupling:
    """A hand coupled to some joints by a spring–damper, following an intent.

    Attributes:
        joints: (m,) indices of the coupled joints in the robot's joint order.
        stiffness: (m,) k [N·m/rad].
        damping: (m,) d [N·m·s/rad].
        intent: t [s] -> (θ_h (m,) [rad], θ̇_h (m,) [rad/s]).
        n: number of robot joints.
    """

    joints: tuple[int, ...]
    stiffness: np.ndarray
    damping: np.ndarray
    intent: Callable[[float], tuple[np.ndarray, np.ndarray]]
    n: int

    def __post_init__(self) -> None:
        m = len(self.joints)
        if np.shape(self.stiffness) != (m,) or np.shape(self.damping) != (m,):
            raise InputError(f"hand coupling: stiffness and damping need one value per coupled joint ({m})")
        if np.any(np.asarray(self.stiffness) < 0) or np.any(np.asarray(self.damping) < 0):
            raise InputError("hand coupling: stiffness and damping must be >= 0")

    def torque(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """τ_ext (n,) [N·m] at time t [s] for the true state q (n,) [rad], dq (n,) [rad/s]."""
        theta, dtheta = self.intent(t)
        idx = list(self.joints)
        out = np.zeros(self.n)
        out[idx] = self.stiffness * (theta - q[idx]) + self.damping * (dtheta - dq[idx])
        return out


@dataclass
class BodyContact:
    """A body (ellipse in the horizontal plane) pressed between the arms.

    Attributes:
        model: pinocchio model of the robot (the TRUE robot's, or any with the same kinematics).
        frames: names of the contact points (frames on the forearms and hands).
        width: body width along y [m] (the hug's target size).
        depth: body depth along x [m].
        center_x: x of the body's centre in the base frame [m].
        stiffness: k [N/m]; damping: d [N·s/m] (on penetration velocity only).
    """

    model: pin.Model
    frames: Sequence[str]
    width: float
    depth: float = 0.30
    center_x: float = 0.40
    stiffness: float = 2000.0
    damping: float = 30.0
    _ids: list[int] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not (0.05 <= self.width <= 1.5 and self.depth > 0):
            raise InputError(f"body contact: width must be in 0.05..1.5 m and depth > 0, got {self.width}, {self.depth}")
        missing = [f for f in self.frames if not self.model.existFrame(f)]
        if missing:
            raise InputError(f"body contact: frames {missing} not in the robot model")
        self._ids = [self.model.getFrameId(f) for f in self.frames]
        self._data = self.model.createData()
        self.last_force = np.zeros(len(self._ids))

    def torque(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """τ_ext (n,) [N·m] for the true state q (n,) [rad], dq (n,) [rad/s]."""
        model, data = self.model, self._data
        pin.forwardKinematics(model, data, q, dq)
        pin.updateFramePlacements(model, data)
        a, b = self.depth / 2.0, self.width / 2.0
        tau = np.zeros(model.nv)
        for k, fid in enumerate(self._ids):
            p = data.oMf[fid].translation
            u = (p[0] - self.center_x) / a
            self.last_force[k] = 0.0
            if abs(u) >= 1.0:
                continue
            surface = b * np.sqrt(1.0 - u * u)
            penetration = surface - abs(p[1])
            if penetration <= 0.0:
                continue
            side = 1.0 if p[1] >= 0 else -1.0
            jac = pin.computeFrameJacobian(model, data, q, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3]
            vy = float(jac[1] @ dq)
            closing = -side * vy  # > 0 while the point moves further in
            force = side * (self.stiffness * penetration + self.damping * max(closing, 0.0))
            self.last_force[k] = force
            tau += jac[1] * force
        return tau
