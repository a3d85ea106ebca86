"""The load of load-dependent Coulomb friction: the nominal model's gravity torque g(q).

The friction term ``fl`` (:mod:`sysid.regressor.friction`) scales a joint's Coulomb shape by
``|g_i(q)|``, the generalized gravity torque of joint i under the **nominal** (CAD) model —
a known function of the measured positions, so the model stays linear in its parameters
(``fl`` multiplies a known column) and the simulated robot can apply exactly that law.

:class:`NominalGravity` evaluates g(q) for a batch of samples (pinocchio's
``computeGeneralizedGravity``), its Jacobian for the excitation's derivatives, and a bound on
``|g_i|`` over every configuration (the simulator's step size). The symbolic twin (the
compiled kernel's source) is :meth:`sysid.regressor.symbolic.SymbolicRegressor.gravity`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from sysid.errors import InputError, ModelError

__all__ = ["NominalGravity"]


@dataclass(frozen=True, eq=False)
class NominalGravity:
    """g(q) [N·m] of a nominal pinocchio model (its reduced model: locked joints at their angles).

    Attributes:
        model: the nominal model; its inertias define the load (an identified model's are never used).
    """

    model: pin.Model
    data: pin.Data = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "data", self.model.createData())

    def __call__(self, q: np.ndarray) -> np.ndarray:
        """g(q) [N·m], the shape of q (..., n) [rad]."""
        q = np.asarray(q, dtype=float)
        if q.shape[-1:] != (self.model.nv,):
            raise InputError(f"nominal gravity needs positions (..., {self.model.nv}) [rad], got {q.shape}")
        flat = q.reshape(-1, self.model.nv)
        out = np.empty_like(flat)
        for k, row in enumerate(flat):
            out[k] = pin.computeGeneralizedGravity(self.model, self.data, row)
        return out.reshape(q.shape)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """dg/dq (n, n) [N·m/rad] at one configuration q (n,), entry [i, j] = dg_i/dq_j."""
        return np.array(pin.computeGeneralizedGravityDerivatives(self.model, self.data, np.asarray(q, dtype=float)))

    def bound(self) -> np.ndarray:
        """(n,) a bound on |g_i(q)| [N·m] (N for a prismatic joint) over every configuration.

        ``|g_i| <= |g0|·Σ_k m_k·r_ik`` over the links k of joint i's subtree, with ``r_ik`` the
        length of the kinematic chain from joint i to link k's centre of mass (the joint
        placements' translations, the prismatic joints' travel, the centre's offset); for a
        prismatic joint i, ``|g0|·Σ_k m_k``.

        Raises:
            ModelError: a prismatic joint without finite position limits below a revolute one.
        """
        m = self.model
        g0 = float(np.linalg.norm(m.gravity.linear))
        out = np.zeros(m.nv)
        for i in range(1, m.njoints):
            reach = {i: 0.0}  # chain length from joint i to joint k's origin [m]
            total = 0.0
            for k in range(i, m.njoints):
                if k != i:
                    if m.parents[k] not in reach:
                        continue  # not in joint i's subtree
                    reach[k] = reach[m.parents[k]] + float(np.linalg.norm(m.jointPlacements[k].translation))
                    reach[k] += self._travel(k) if not self._prismatic(i) else 0.0
                arm = 1.0 if self._prismatic(i) else reach[k] + float(np.linalg.norm(m.inertias[k].lever))
                total += float(m.inertias[k].mass) * arm
            out[m.joints[i].idx_v] = g0 * total
        return out

    def _prismatic(self, k: int) -> bool:
        kind = self.model.joints[k].shortname()
        return kind == "JointModelPrismaticUnaligned" or kind[-2:-1] == "P"

    def _travel(self, k: int) -> float:
        """Largest |q| of a prismatic joint k [m] (0 for a revolute one)."""
        if not self._prismatic(k):
            return 0.0
        idx = self.model.joints[k].idx_q
        lim = max(abs(float(self.model.lowerPositionLimit[idx])), abs(float(self.model.upperPositionLimit[idx])))
        if not np.isfinite(lim):
            raise ModelError(f"prismatic joint {self.model.names[k]!r} has no finite limits: the load of "
                             "load-dependent Coulomb friction is unbounded; give it position limits")
        return lim
