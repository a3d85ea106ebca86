"""The friction force law with known values: what the simulated robot and the runtime models apply.

A :class:`FrictionLaw` holds each term's per-joint values and sums the table's columns
(:data:`sysid.regressor.friction.FRICTION_TERMS`) times those values, the same functions the
regressor uses, so that column × value equals the applied force. A law holding a non-zero
load-dependent Coulomb term carries the nominal model's gravity
(:class:`sysid.regressor.load.NominalGravity`) and needs the positions.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from sysid.errors import InputError
from sysid.regressor.friction import (DEFAULT_COULOMB_EPS, DEFAULT_STRIBECK_VELOCITY, TERM_BY_NAME, TERMS,
                                      JointSamples)

__all__ = ["FrictionLaw"]


@dataclass(frozen=True)
class FrictionLaw:
    """Per-joint friction force with known values: what the simulator and the runtime apply.

    Attributes:
        values: term -> (n,) values (0 where a joint lacks the term), terms of :data:`TERMS`.
        coulomb_eps: velocity scale of the Coulomb shape [rad/s].
        stribeck_velocity: Stribeck velocity [rad/s].
        gravity: the nominal model's :class:`~sysid.regressor.load.NominalGravity` (g(q) and its
            bound), required when a term needs it (``fl``).
    """

    values: Mapping[str, np.ndarray]
    coulomb_eps: float = DEFAULT_COULOMB_EPS
    stribeck_velocity: float = DEFAULT_STRIBECK_VELOCITY
    gravity: Any = None

    def __post_init__(self) -> None:
        unknown = sorted(set(self.values) - set(TERMS))
        if unknown:
            raise InputError(f"friction law: unknown term(s) {unknown}; choose from {list(TERMS)}")
        object.__setattr__(self, "values", {t: np.asarray(self.values[t], dtype=float) for t in TERMS
                                            if t in self.values})
        object.__setattr__(self, "_needs_gravity", any(TERM_BY_NAME[t].needs_gravity and np.any(v)
                                                       for t, v in self.values.items()))
        if self.needs_gravity and self.gravity is None:
            raise InputError("friction law: load-dependent Coulomb (fl) needs the nominal model's gravity "
                             "(gravity=NominalGravity(robot.model))")

    @property
    def needs_gravity(self) -> bool:
        """Whether a non-zero term of the law reads the nominal gravity torque (so :meth:`torque` needs q)."""
        return self.__dict__["_needs_gravity"]

    def gravity_bound(self) -> np.ndarray:
        """(n,) bound on the nominal |g_i(q)| [N·m] over every configuration (computed once)."""
        if "_bound" not in self.__dict__:
            object.__setattr__(self, "_bound", self.gravity.bound())
        return self.__dict__["_bound"]

    def torque(self, dq: np.ndarray, ddq: np.ndarray | None = None, q: np.ndarray | None = None) -> np.ndarray:
        """τ_f [N·m] of the friction terms (mass-matrix terms excluded), shape of dq (..., n) [rad/s].

        Sums the table's terms in order (``fv·dq + fc·s(dq) + fo + ...``).

        Args:
            dq: (..., n) velocities [rad/s]; ddq: accelerations (unused by force terms);
            q: (..., n) positions [rad], required when :attr:`needs_gravity`.

        Raises:
            InputError: a load-dependent term without q.
        """
        dq = np.asarray(dq, dtype=float)
        g = None
        if self.needs_gravity:
            if q is None:
                raise InputError("friction law: load-dependent Coulomb (fl) needs the joint positions q")
            g = self.gravity(np.broadcast_to(np.asarray(q, dtype=float), dq.shape))
        x = JointSamples(dq, ddq, g)
        total = None
        for name, value in self.values.items():
            term = TERM_BY_NAME[name]
            if term.in_mass_matrix or (term.needs_gravity and g is None):  # in the mass matrix, or all zero
                continue
            part = value * term.column(np, x, self)
            total = part if total is None else total + part
        if total is None:
            return np.zeros_like(dq)
        return total if np.shape(total) == dq.shape else np.broadcast_to(total, dq.shape).copy()

    def slope(self) -> np.ndarray:
        """(n,) a bound on |dτ_f/dq̇| per joint [N·m·s/rad] (the simulator's stiffness)."""
        total = None
        for name, value in self.values.items():
            part = TERM_BY_NAME[name].slope(np.abs(value), self)
            total = part if total is None else total + part
        return total
