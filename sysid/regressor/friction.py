"""Joint friction and motor terms that sit beside the rigid-body regressor.

Per joint, eq. 2 of the EveR6 paper with optional extras::

    tau_f = fv * dq + fc * s(dq) + fo + Ia * ddq

``fv`` viscous [N·m·s/rad], ``fc`` Coulomb [N·m], ``fo`` a constant offset [N·m] (current
sensor bias, unbalanced cabling), ``Ia`` the armature [kg·m²] (rotor inertia through the gear,
N²·J_rotor). The Coulomb shape ``s`` is ``sign`` in the paper; sysid uses the smooth
``tanh(dq / eps)`` (``eps`` = ``coulomb_eps`` rad/s, 0 gives ``sign``), the same function in
the regressor and in the simulated robot, so the model has no kink for an integrator to trip on.

The default eps = 0.05 rad/s (≈ 3°/s; 96 % of the Coulomb level at 0.1 rad/s) stands for the
pre-sliding regime in which gear friction builds up over a small velocity range rather than
switching at once. It also matters for identification at the paper's 100 Hz: a sharper switch
makes the arm's acceleration jump at every velocity reversal faster than 100 Hz samples can
resolve, and that unresolvable content shows up as model error (measured: validation RMSE
13 % above the current-noise floor with eps = 0.01, 2 % with eps = 0.05, ever6 paper preset).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np

from sysid.errors import InputError

__all__ = ["FrictionModel", "TERMS", "DEFAULT_TERMS", "DEFAULT_COULOMB_EPS", "coulomb_shape"]

#: Friction/motor terms in column order; the suffix of their parameter names (``joint2.fv``).
TERMS: tuple[str, ...] = ("fv", "fc", "fo", "Ia")
#: The default per-joint model: viscous and Coulomb, as in the paper.
DEFAULT_TERMS: tuple[str, ...] = ("fv", "fc")
#: Default velocity scale of the smooth Coulomb shape [rad/s].
DEFAULT_COULOMB_EPS: float = 0.05

_ALIASES = {"viscous": "fv", "coulomb": "fc", "offset": "fo", "armature": "Ia"}


def coulomb_shape(dq: np.ndarray, eps: float = DEFAULT_COULOMB_EPS) -> np.ndarray:
    """The Coulomb friction shape s(dq): ``tanh(dq/eps)``, or ``sign(dq)`` when eps == 0.

    Args:
        dq: joint velocities [rad/s], any shape.
        eps: velocity scale [rad/s] (>= 0).
    """
    dq = np.asarray(dq, dtype=float)
    return np.sign(dq) if eps == 0.0 else np.tanh(dq / eps)


@dataclass(frozen=True)
class FrictionModel:
    """Which friction/motor terms each joint has.

    Attributes:
        joints: joint names, in the robot's order.
        terms: per joint, a tuple of terms from :data:`TERMS` (in that order).
        coulomb_eps: velocity scale of the smooth Coulomb shape [rad/s].
    """

    joints: tuple[str, ...]
    terms: tuple[tuple[str, ...], ...]
    coulomb_eps: float = DEFAULT_COULOMB_EPS

    def __post_init__(self) -> None:
        if len(self.joints) != len(self.terms):
            raise InputError(f"friction model: {len(self.joints)} joints but {len(self.terms)} term lists")
        for joint, terms in zip(self.joints, self.terms):
            unknown = [t for t in terms if t not in TERMS]
            if unknown:
                raise InputError(f"friction model of {joint}: unknown term(s) {unknown}; choose from {list(TERMS)}")
            if tuple(t for t in TERMS if t in terms) != tuple(terms):
                raise InputError(f"friction model of {joint}: terms {list(terms)} must be unique and in order {TERMS}")
        if not (math.isfinite(self.coulomb_eps) and self.coulomb_eps >= 0.0):
            raise InputError(f"coulomb_eps must be >= 0 rad/s, got {self.coulomb_eps!r}")

    @classmethod
    def uniform(cls, joints: Iterable[str], terms: Iterable[str] = DEFAULT_TERMS,
                coulomb_eps: float = DEFAULT_COULOMB_EPS) -> FrictionModel:
        """The same terms on every joint. Accepts long names (viscous, coulomb, offset, armature)."""
        joints = tuple(joints)
        chosen = {_ALIASES.get(t, t) for t in terms}
        ordered = tuple(t for t in TERMS if t in chosen) + tuple(sorted(chosen - set(TERMS)))
        return cls(joints, tuple(ordered for _ in joints), coulomb_eps)

    @classmethod
    def per_joint(cls, joints: Iterable[str], terms: Mapping[str, Iterable[str]],
                  default: Iterable[str] = DEFAULT_TERMS, coulomb_eps: float = DEFAULT_COULOMB_EPS) -> FrictionModel:
        """Terms chosen joint by joint; joints not in ``terms`` get ``default``."""
        joints = tuple(joints)
        unknown = sorted(set(terms) - set(joints))
        if unknown:
            raise InputError(f"friction model names unknown joint(s) {unknown}; the joints are {list(joints)}")
        out = []
        for joint in joints:
            chosen = {_ALIASES.get(t, t) for t in terms.get(joint, default)}
            out.append(tuple(t for t in TERMS if t in chosen) + tuple(sorted(chosen - set(TERMS))))
        return cls(joints, tuple(out), coulomb_eps)

    @property
    def names(self) -> tuple[str, ...]:
        """Parameter names, ``joint.term``, joint by joint."""
        return tuple(f"{j}.{t}" for j, terms in zip(self.joints, self.terms) for t in terms)

    def has(self, joint_index: int, term: str) -> bool:
        """Whether joint ``joint_index`` carries ``term``."""
        return term in self.terms[joint_index]

    def columns(self, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """The friction block of the regressor.

        Args:
            dq: (N, n) joint velocities [rad/s].
            ddq: (N, n) joint accelerations [rad/s²].

        Returns:
            (N, n, n_f) with joint i's torque depending only on joint i's columns.
        """
        dq = np.atleast_2d(np.asarray(dq, dtype=float))
        ddq = np.atleast_2d(np.asarray(ddq, dtype=float))
        n = len(self.joints)
        out = np.zeros((dq.shape[0], n, len(self.names)))
        col = 0
        shape = coulomb_shape(dq, self.coulomb_eps)
        for i, terms in enumerate(self.terms):
            for term in terms:
                if term == "fv":
                    out[:, i, col] = dq[:, i]
                elif term == "fc":
                    out[:, i, col] = shape[:, i]
                elif term == "fo":
                    out[:, i, col] = 1.0
                else:  # "Ia"
                    out[:, i, col] = ddq[:, i]
                col += 1
        return out
