"""The linear-in-parameters joint torque model, eq. 4: ``tau = Y(q, dq, ddq) · phi``.

Columns: for each identified joint's link (in joint order) pinocchio's ten standard inertial
parameters ``[m, mx, my, mz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz]`` (first moments m·c and the
inertia about the link frame origin, in the link frame), then per joint the friction/motor
terms of its :class:`FrictionModel`. Parameter names are ``link.m``, ``joint.fv`` and so on.

The reflected rotor inertia (armature) is part of the robot model. Where a joint does not
identify it (no ``Ia`` column) it is a known torque ``Ia_nominal · ddq`` that
:meth:`Regressor.known_torque` returns, so that always
``Y · phi + known_torque == RNEA(q, dq, ddq) + tau_f`` with RNEA including the armature.

Most of Y is structurally zero: joint j's row touches only the links of its own subtree (for
a dual-arm robot, its own arm's downstream links) and its own friction terms; within those
links a few entries vanish identically too (a link's mass never acts on its own revolute
joint). :attr:`Regressor.layout` keeps, row by row, the non-zero entries that are base
columns (the others are fixed combinations of them) and :meth:`Regressor.compact` evaluates
only those, ``(N, nnz)`` instead of ``(N, n, p)`` — for ever6 with 12 joints 310 of 1728
entries, which is what the fit filters and sums — with pinocchio, or with a generated C
kernel of the same algebra (:mod:`sysid.regressor.kernel`) that avoids a Python call per sample.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import pinocchio as pin

from sysid.errors import InputError
from sysid.model.robot import RobotSpec
from sysid.regressor.friction import TERM_BY_NAME, FrictionModel

__all__ = ["Regressor", "RegressorLayout", "INERTIAL_NAMES"]

#: Suffixes of the ten inertial parameters of a link, pinocchio's order.
INERTIAL_NAMES: tuple[str, ...] = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")


def _as_samples(name: str, array: np.ndarray, n: int) -> np.ndarray:
    array = np.asarray(array, dtype=float)
    if array.ndim == 1:
        array = array[None, :]
    if array.ndim != 2 or array.shape[1] != n:
        raise InputError(f"{name} must have shape (N, {n}) (samples along axis 0), got {array.shape}")
    return array


#: Random states probed for the structural non-zeros (an analytic entry that is not identically
#: zero vanishes at a random state with probability 0).
_PATTERN_STATES = 32
#: Largest error, relative to max |Y|, of rows rebuilt from base columns on the probe states
#: (measured ~2e-15 on ever6); beyond it the layout keeps every non-zero column.
_REBUILD_TOL = 1e-10
#: Samples evaluated between two gathers of the non-zeros (a buffer that stays in cache).
_GATHER_BLOCK = 32


@dataclass(frozen=True)
class RegressorLayout:
    """Which entries of Y the fit needs, joint row by joint row, and how to rebuild the rest.

    Row j of Y is non-zero only on its *support* (the columns of its own subtree's links and
    its own friction terms). Within the support, the dependent columns of the base
    parameters are fixed combinations of base columns (``Y = Y[:, base] @ E`` for every
    state), so row j is rebuilt exactly from the base columns non-zero on it:
    ``Y[:, j, support[j]] = Z[:, offsets[j]:offsets[j + 1]] @ maps[j]``. For ever6 with 12
    joints that is 310 compact columns for 1728 entries (404 non-zero).

    Attributes:
        columns: per joint j, the standard columns (r_j,) evaluated for its row (ascending).
        offsets: (n + 1,) start of each joint's block in the compact columns.
        flat: (nnz,) index of each compact entry in a flattened (n, p) regressor.
        support: per joint j, the standard columns (s_j,) where its row is non-zero.
        maps: per joint j, (r_j, s_j) with ``Y[:, j, support[j]] = Z_j @ maps[j]``.
        reduced: whether the rows were reduced to base columns (else ``maps`` are identities).
    """

    columns: tuple[np.ndarray, ...]
    offsets: np.ndarray
    flat: np.ndarray
    support: tuple[np.ndarray, ...]
    maps: tuple[np.ndarray, ...]
    reduced: bool

    @property
    def nnz(self) -> int:
        """Number of compact columns."""
        return int(self.offsets[-1])

    def square_index(self, n_params: int) -> tuple[np.ndarray, ...]:
        """Per joint j, the flat indices of its support's block in a (p, p) matrix (row-major): where
        its Gram product goes (built once per p: every window's sums place 2n such blocks)."""
        cache = self.__dict__.setdefault("_square_index", {})
        if n_params not in cache:
            cache[n_params] = tuple((s[:, None] * n_params + s[None, :]).ravel() for s in self.support)
        return cache[n_params]

    @classmethod
    def of(cls, n_params: int, columns: list[np.ndarray], support: list[np.ndarray], maps: list[np.ndarray],
           reduced: bool) -> RegressorLayout:
        """Offsets and flat indices from per-row columns."""
        offsets = np.concatenate([[0], np.cumsum([len(c) for c in columns])]).astype(int)
        flat = np.concatenate([j * n_params + np.asarray(c, dtype=int) for j, c in enumerate(columns)])
        return cls(tuple(np.asarray(c, dtype=int) for c in columns), offsets, flat,
                   tuple(np.asarray(c, dtype=int) for c in support), tuple(maps), reduced)


@dataclass(frozen=True)
class Regressor:
    """Regressor of a robot's identified joints.

    Attributes:
        robot: the robot (its reduced model is used).
        friction: friction/motor terms per joint; defaults to viscous + Coulomb everywhere.
    """

    robot: RobotSpec
    friction: FrictionModel | None = None
    names: tuple[str, ...] = field(init=False)
    n_inertial: int = field(init=False)

    def __post_init__(self) -> None:
        friction = self.friction or FrictionModel.uniform(self.robot.joints)
        if friction.joints != self.robot.joints:
            raise InputError(
                f"friction model joints {list(friction.joints)} differ from the robot's {list(self.robot.joints)}"
            )
        inertial = tuple(f"{link}.{p}" for link in self.robot.link_names for p in INERTIAL_NAMES)
        object.__setattr__(self, "friction", friction)
        object.__setattr__(self, "names", inertial + friction.names)
        object.__setattr__(self, "n_inertial", len(inertial))

    @property
    def n_joints(self) -> int:
        """Number of identified joints n."""
        return self.robot.dof

    @property
    def n_params(self) -> int:
        """Number of standard parameters p."""
        return len(self.names)

    def nominal(self) -> np.ndarray:
        """Standard parameters of the nominal model, shape (p,), SI units (a copy of those computed once:
        cross-validation asks for them per fold)."""
        return self._nominal.copy()

    @cached_property
    def _nominal(self) -> np.ndarray:
        model = self.robot.model
        inertial = np.concatenate([model.inertias[j].toDynamicParameters() for j in range(1, model.njoints)])
        fr = [TERM_BY_NAME[t].nominal(self.robot.friction[i], model.armature[i])
              for i, terms in enumerate(self.friction.terms) for t in terms]
        return np.concatenate([inertial, np.array(fr, dtype=float)])

    def armature_known(self) -> np.ndarray:
        """Armature [kg·m²] treated as known (joints without an ``Ia`` column), shape (n,)."""
        arm = np.array(self.robot.model.armature, dtype=float).copy()
        for i in range(self.n_joints):
            if any(TERM_BY_NAME[t].in_mass_matrix for t in self.friction.terms[i]):
                arm[i] = 0.0
        return arm

    def matrix(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """The regressor for a batch of samples.

        Args:
            q: (N, n) positions [rad]; dq: (N, n) velocities [rad/s]; ddq: (N, n)
                accelerations [rad/s²]. A single sample may be given as (n,).

        Returns:
            (N, n, p): ``Y[k] @ phi`` is the joint torque [N·m] of sample k.
        """
        n = self.n_joints
        q = _as_samples("q", q, n)
        dq = _as_samples("dq", dq, n)
        ddq = _as_samples("ddq", ddq, n)
        if not (q.shape == dq.shape == ddq.shape):
            raise InputError(f"q, dq, ddq must have the same shape, got {q.shape}, {dq.shape}, {ddq.shape}")
        model = self.robot.model
        data = model.createData()
        out = np.empty((q.shape[0], n, self.n_params))
        for k in range(q.shape[0]):
            out[k, :, : self.n_inertial] = pin.computeJointTorqueRegressor(model, data, q[k], dq[k], ddq[k])
        out[:, :, self.n_inertial:] = self.friction.columns(dq, ddq, self._load(q))
        return out

    @cached_property
    def nominal_gravity(self):  # -> sysid.regressor.load.NominalGravity
        """g(q) of the robot's nominal model: the load of load-dependent Coulomb friction (``fl``)."""
        from sysid.regressor.load import NominalGravity

        return NominalGravity(self.robot.model)

    def _load(self, q: np.ndarray) -> np.ndarray | None:
        """(N, n) nominal gravity torque [N·m] where the friction model needs it, else None."""
        return self.nominal_gravity(q) if self.friction.needs_gravity else None

    @cached_property
    def base(self):  # -> sysid.regressor.base.BaseParameters (imported lazily: base imports this module)
        """The base parameters of this regressor (:func:`sysid.regressor.base.base_parameters`, computed once)."""
        from sysid.regressor.base import base_parameters

        return base_parameters(self)

    @cached_property
    def layout(self) -> RegressorLayout:
        """The entries the fit evaluates (probed once, at seeded random states; see RegressorLayout)."""
        n, p = self.n_joints, self.n_params
        rng = np.random.default_rng(12345)
        lim = self.robot.limit_arrays()
        lo = np.where(np.isfinite(lim["lower"]), lim["lower"], -np.pi)
        hi = np.where(np.isfinite(lim["upper"]), lim["upper"], np.pi)
        states = (rng.uniform(lo, hi, (_PATTERN_STATES, n)), rng.standard_normal((_PATTERN_STATES, n)),
                  rng.standard_normal((_PATTERN_STATES, n)))
        y = self.matrix(*states)
        support = [np.flatnonzero(np.any(y[:, j] != 0.0, axis=0)) for j in range(n)]
        plain = RegressorLayout.of(p, support, support, [np.eye(len(c)) for c in support], False)
        base = self.base
        position = np.full(p, -1)
        position[base.base_index] = np.arange(base.rank)
        columns = [c[position[c] >= 0] for c in support]
        maps = [base.E[position[b]][:, c] for b, c in zip(columns, support)]
        reduced = RegressorLayout.of(p, columns, support, maps, True)
        # Use the reduction only where it rebuilds the probed rows to rounding error.
        scale = max(float(np.max(np.abs(y))), 1e-300)
        for j in range(n):
            rebuilt = y[:, j, columns[j]] @ maps[j]
            if np.max(np.abs(rebuilt - y[:, j, support[j]]), initial=0.0) > _REBUILD_TOL * scale:
                return plain
        return reduced

    def prepare(self) -> Regressor:
        """Compute once what every evaluation needs (the layout, its friction entries, the compiled
        kernel when one can be had): before forking workers, so that each inherits them instead of
        computing them again (0.04 s for 12-joint ever6). Returns self."""
        from sysid.regressor.kernel import backend_setting, compiled_kernel

        _ = self.layout, self.friction_entries, self._gather_index
        if backend_setting() != "pinocchio":
            compiled_kernel(self, required=backend_setting() == "compiled")
        return self

    @cached_property
    def _gather_index(self) -> np.ndarray:
        """Per compact entry, its place in a row ``[inertial block (n·n_inertial), friction values]``."""
        n, ni, p = self.n_joints, self.n_inertial, self.n_params
        row, col = np.divmod(self.layout.flat, p)
        return np.where(col < ni, row * ni + col, n * ni + (col - ni))

    @property
    def _friction_rows(self) -> np.ndarray:
        """Per friction column, the joint (row) it acts on."""
        return np.array([i for i, terms in enumerate(self.friction.terms) for _ in terms], dtype=int)

    def _friction_values(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """Per friction column c, its value on its own joint's row, (N, n_f) (see FrictionModel.columns)."""
        return self.friction.values(dq, ddq, self._load(q))

    @cached_property
    def friction_entries(self) -> tuple[np.ndarray, np.ndarray]:
        """The compact entries that are friction values: their indices into :meth:`compact`'s columns,
        and each one's friction column (of :meth:`FrictionModel.values`), both (n_fe,)."""
        index = self._gather_index
        n_y = self.n_joints * self.n_inertial
        entries = np.flatnonzero(index >= n_y)
        return entries, index[entries] - n_y

    def friction_compact(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """The friction entries of :meth:`compact` alone (no rigid-body algebra): (N, n_fe), the
        columns ``friction_entries[0]`` of ``compact(q, dq, ddq)``, the same numbers.

        Args:
            q, dq, ddq: (N, n) positions [rad], velocities [rad/s], accelerations [rad/s²].
        """
        n = self.n_joints
        q, dq, ddq = _as_samples("q", q, n), _as_samples("dq", dq, n), _as_samples("ddq", ddq, n)
        return self._friction_values(q, dq, ddq)[:, self.friction_entries[1]]

    def compact(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray, backend: str | None = None) -> np.ndarray:
        """The layout's entries of the regressor for a batch of samples (see :attr:`layout`).

        Args:
            q: (N, n) positions [rad]; dq: (N, n) velocities [rad/s]; ddq: (N, n)
                accelerations [rad/s²].
            backend: ``"pinocchio"`` (one pinocchio call per sample), ``"compiled"`` (the
                generated C kernel of :mod:`sysid.regressor.kernel`, required), ``"auto"``
                (the kernel when one can be built) or None (``SYSID_REGRESSOR_KERNEL``, auto).

        Returns:
            (N, nnz): ``Z[k, offsets[j] + i] == Y[k, j, columns[j][i]]``; with pinocchio bit for
            bit the entries :meth:`matrix` returns, with the kernel the same to rounding
            (checked to 1e-9 when it is built, measured 3e-16). :meth:`expand` rebuilds Y.
        """
        from sysid.regressor.kernel import backend_setting, compiled_kernel

        n = self.n_joints
        q = _as_samples("q", q, n)
        dq = _as_samples("dq", dq, n)
        ddq = _as_samples("ddq", ddq, n)
        if not (q.shape == dq.shape == ddq.shape):
            raise InputError(f"q, dq, ddq must have the same shape, got {q.shape}, {dq.shape}, {ddq.shape}")
        backend = backend_setting() if backend is None else backend
        if backend not in ("auto", "pinocchio", "compiled"):
            raise InputError(f"regressor backend must be auto, pinocchio or compiled, got {backend!r}")
        lay = self.layout
        kernel = None if backend == "pinocchio" else compiled_kernel(self, required=backend == "compiled")
        if kernel is not None:
            return kernel(q, dq, ddq, np.empty((q.shape[0], lay.nnz)))
        model = self.robot.model
        data = model.createData()
        total, ni = q.shape[0], self.n_inertial
        out = np.empty((total, lay.nnz))
        # Pinocchio returns a fresh (n, n_inertial) array per call. Copying it into a small
        # buffer that stays in cache and gathering the non-zeros every _GATHER_BLOCK samples
        # costs far less than filling a whole-window (N, n, p) array (page faults, traffic).
        # A buffer row is [the flattened inertial block, the friction values].
        n_y = n * ni
        buf = np.empty((_GATHER_BLOCK, n_y + len(self._friction_rows)))
        inertial = buf[:, :n_y].reshape(_GATHER_BLOCK, n, ni)
        index = self._gather_index
        friction = self._friction_values(q, dq, ddq)
        regressor = pin.computeJointTorqueRegressor
        for start in range(0, total, _GATHER_BLOCK):
            stop = min(start + _GATHER_BLOCK, total)
            for i, (qk, vk, ak) in enumerate(zip(q[start:stop], dq[start:stop], ddq[start:stop])):
                inertial[i] = regressor(model, data, qk, vk, ak)
            buf[: stop - start, n_y:] = friction[start:stop]
            np.take(buf[: stop - start], index, axis=1, out=out[start:stop])
        return out

    def expand(self, z: np.ndarray) -> np.ndarray:
        """The full regressor (N, n, p) of a compact one (N, nnz), rebuilt with the layout's maps."""
        z = np.asarray(z, dtype=float)
        lay = self.layout
        out = np.zeros((z.shape[0], self.n_joints, self.n_params))
        for j in range(self.n_joints):
            out[:, j, lay.support[j]] = z[:, lay.offsets[j]:lay.offsets[j + 1]] @ lay.maps[j]
        return out

    def stacked(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """Eq. 5: the regressors of N samples stacked into shape (N·n, p), sample-major."""
        y = self.matrix(q, dq, ddq)
        return y.reshape(-1, self.n_params)

    def known_torque(self, ddq: np.ndarray) -> np.ndarray:
        """Torque [N·m] of the known (not identified) armature, shape (N, n)."""
        ddq = _as_samples("ddq", ddq, self.n_joints)
        return ddq * self.armature_known()

    def torque(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray, phi: np.ndarray) -> np.ndarray:
        """Joint torque ``Y·phi + known`` [N·m], shape (N, n), for parameters phi of shape (p,)."""
        phi = np.asarray(phi, dtype=float)
        if phi.shape != (self.n_params,):
            raise InputError(f"phi must have shape ({self.n_params},), got {phi.shape}")
        return self.matrix(q, dq, ddq) @ phi + self.known_torque(ddq)
