"""One arm as a standard DH chain in the global base frame, and its forward kinematics.

Seed 001 describes each 4-DOF arm of the VSA torso by a DH table (Tables 2.1, 2.2) with the
transform of eq. 2.2 between consecutive frames::

    A_i^{i-1}(q_i) = Rz(θ_initial_i + q_i) · Tz(d_i) · Tx(a_i) · Rx(α_i)
    A_4^0 = A_1^0 A_2^1 A_3^2 A_4^3                                   (eq. 2.3)
    p_0 = o_4^0 + R_4^0 p_4                                           (eq. 2.4)

The chain's frame 0 sits in the global base frame (the report's §2.2.1: z up, x forward,
origin at the right arm's frame 0) at the pose ``base``: eq. 2.13 for the right arm and its
mirror-consistent counterpart for the left arm, both read from the bundled ``torso.yaml``
(the same file the pinocchio model is built from). ``q = θ − θ_initial``, so q = 0 is the
tables' initial configuration. The tool point ``p_4`` defaults to the origin of frame 4,
the frame ``r_ee`` / ``l_ee`` of the model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from sysid.errors import InputError, ModelError
from sysid.model.dh import DHRow, dh_chain_fk

__all__ = ["ArmChain", "ARMS", "arm_chain", "forward_kinematics", "end_effector_position", "frame_origins_axes"]

#: Arm names of a DH robot's tables.
ARMS: tuple[str, ...] = ("right", "left")


def _frozen(values: object, shape: tuple[int, ...], what: str) -> np.ndarray:
    arr = np.array(values, dtype=float)
    if arr.shape != shape or not np.isfinite(arr).all():
        raise ModelError(f"arm chain {what}: expected finite values of shape {shape}, got shape {arr.shape}")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class ArmChain:
    """A serial arm described by standard DH rows, placed in the global base frame.

    Attributes:
        name: arm name, e.g. ``"right"``.
        joints: joint names in chain order (model names, e.g. ``r_joint1``..``r_joint4``).
        rows: the DH table, one :class:`~sysid.model.dh.DHRow` per joint.
        base: (4, 4) pose of frame 0 in the global base frame (homogeneous, SI).
        lower: (n,) lower limits of q [rad]. upper: (n,) upper limits of q [rad].
        tool: (3,) tool point p_n in the last DH frame [m] (eq. 2.4), zero by default.
        ee_frame: name of the model frame at the end effector (for cross-checks).

    Raises:
        ModelError: sizes disagree, a non-rigid base, or a lower limit above an upper one.
    """

    name: str
    joints: tuple[str, ...]
    rows: tuple[DHRow, ...]
    base: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    tool: np.ndarray = field(default_factory=lambda: np.zeros(3))
    ee_frame: str = ""

    def __post_init__(self) -> None:
        n = len(self.rows)
        if n == 0 or len(self.joints) != n:
            raise ModelError(f"arm {self.name!r}: {len(self.joints)} joint names for {n} DH rows; give one per row")
        object.__setattr__(self, "joints", tuple(self.joints))
        object.__setattr__(self, "rows", tuple(self.rows))
        base = _frozen(self.base, (4, 4), f"{self.name!r} base")
        rot = base[:3, :3]
        if not (np.allclose(rot @ rot.T, np.eye(3), atol=1e-9) and np.linalg.det(rot) > 0
                and np.allclose(base[3], [0, 0, 0, 1])):
            raise ModelError(f"arm {self.name!r}: base is not a rigid transform; give a rotation and a translation")
        object.__setattr__(self, "base", base)
        object.__setattr__(self, "lower", _frozen(self.lower, (n,), f"{self.name!r} lower limits"))
        object.__setattr__(self, "upper", _frozen(self.upper, (n,), f"{self.name!r} upper limits"))
        object.__setattr__(self, "tool", _frozen(self.tool, (3,), f"{self.name!r} tool point"))
        if (self.lower > self.upper).any():
            raise ModelError(f"arm {self.name!r}: a lower joint limit exceeds its upper one; fix the limits")

    @property
    def dof(self) -> int:
        """Number of joints n."""
        return len(self.rows)

    @property
    def shoulder(self) -> np.ndarray:
        """(3,) the point where the joint axes 2 and 3 meet (frame 1 origin) [m], global frame.

        For the torso's arms (``a_1 = a_2 = d_2 = 0``) it does not move with q.
        """
        return dh_chain_fk(self.rows[:1], [0.0], self.base)[0][:3, 3].copy()

    @property
    def reach_bounds(self) -> tuple[float, float]:
        """(r_min, r_max) [m]: the distances from :attr:`shoulder` the tool can have with
        joints free (links after frame 1 fold onto or stretch along each other)."""
        lengths = [math.hypot(r.a, r.d) for r in self.rows[1:]] + [float(np.linalg.norm(self.tool))]
        longest = max(lengths)
        return max(0.0, 2.0 * longest - sum(lengths)), float(sum(lengths))

    def check_q(self, q: np.ndarray) -> np.ndarray:
        """``q`` as a float array of shape (n,) or (N, n) [rad].

        Raises:
            InputError: another shape or non-finite values.
        """
        arr = np.asarray(q, dtype=float)
        if arr.shape[-1:] != (self.dof,) or arr.ndim > 2 or not np.isfinite(arr).all():
            raise InputError(
                f"arm {self.name!r}: expected finite joint angles of shape ({self.dof},) or (N, {self.dof}) [rad], "
                f"got shape {arr.shape}"
            )
        return arr

    def clip(self, q: np.ndarray) -> np.ndarray:
        """``q`` [rad], (n,) or (N, n), clipped to the joint limits."""
        return np.clip(q, self.lower, self.upper)

    def middle(self) -> np.ndarray:
        """(n,) middle of each joint range [rad]."""
        return 0.5 * (self.lower + self.upper)


def forward_kinematics(chain: ArmChain, q: np.ndarray) -> np.ndarray:
    """Eq. 2.3 with the base pose: the (4, 4) pose of the last DH frame in the global frame.

    Args:
        chain: the arm.
        q: (n,) joint angles [rad] (q = θ − θ_initial).

    Returns:
        (4, 4) homogeneous transform, translations in metres.
    """
    q = chain.check_q(q)
    if q.ndim != 1:
        raise InputError(f"arm {chain.name!r}: forward_kinematics takes one configuration (n,), got {q.shape}")
    return dh_chain_fk(chain.rows, q, chain.base)[-1]


def end_effector_position(chain: ArmChain, q: np.ndarray) -> np.ndarray:
    """Eq. 2.4: the tool point p_0 = o_n^0 + R_n^0 p_n in the global frame.

    Args:
        chain: the arm.
        q: (n,) or (N, n) joint angles [rad].

    Returns:
        (3,) or (N, 3) positions [m].
    """
    q = chain.check_q(q)
    if q.ndim == 2:
        return np.array([end_effector_position(chain, row) for row in q]).reshape(-1, 3)
    frame = dh_chain_fk(chain.rows, q, chain.base)[-1]
    return frame[:3, 3] + frame[:3, :3] @ chain.tool


def frame_origins_axes(chain: ArmChain, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Origins p_0..p_n and z-axes z_0..z_n of the DH frames in the global frame.

    Args:
        chain: the arm.
        q: (n,) joint angles [rad].

    Returns:
        ``(origins, axes)``, each (n + 1, 3): origins [m], unit z-axes (joint i turns about z_{i-1}).
    """
    q = chain.check_q(q)
    frames = [chain.base, *dh_chain_fk(chain.rows, q, chain.base)]
    return np.array([f[:3, 3] for f in frames]), np.array([f[:3, 2] for f in frames])


def arm_chain(arm: str, robot: str | None = None, config: dict | None = None) -> ArmChain:
    """The DH chain of one arm of a robot whose registry entry has DH arm tables.

    Args:
        arm: ``"right"`` or ``"left"``.
        robot: registered robot name; None: the first registry entry with DH tables
            (:func:`sysid.model.registry.dh_arm_tables`).
        config: parsed DH tables (the layout of the bundled ``torso.yaml``); the robot's own when None.

    Raises:
        InputError: an unknown arm, or a robot without DH tables.
    """
    from sysid.model.registry import dh_arm_tables

    tables = config if config is not None else dh_arm_tables(robot)[1]
    if arm not in ARMS:
        raise InputError(f"arm: expected one of {list(ARMS)}, got {arm!r}; use --arm right or --arm left")
    spec = tables["arms"][arm]
    base = np.eye(4)
    base[:3, :3] = np.array(spec["base_rotation"], dtype=float)
    base[:3, 3] = np.array(spec["base_position"], dtype=float)
    rows = tuple(DHRow(a, math.radians(alpha), d, math.radians(theta)) for a, alpha, d, theta in spec["dh"])
    limits = np.radians(np.array(spec["limits_deg"], dtype=float))
    prefix = spec["prefix"]
    return ArmChain(name=arm, joints=tuple(f"{prefix}joint{i}" for i in range(1, len(rows) + 1)), rows=rows,
                    base=base, lower=limits[:, 0], upper=limits[:, 1], ee_frame=f"{prefix}ee")
