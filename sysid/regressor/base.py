"""Base parameters: the identifiable combinations of the standard parameters (Gautier).

Many standard parameters never change the joint torques (a link's inertia about an axis
no joint turns, the mass of a link at the base...) or only change them together. Numerical
QR with column pivoting of a regressor stacked over random states (Gautier 1990) finds:

* the numerical rank r: how many independent combinations exist;
* r *base columns* of the standard regressor that stay independent;
* the matrix K with ``Y[:, dependent] = Y[:, base] @ K``, so that
  ``Y @ phi = Y[:, base] @ beta`` with ``beta = phi[base] + K @ phi[dependent] = E @ phi``.

``E`` (r × p) is the standard→base map; base parameter k is named after its base column and
described by the combination it stands for.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sysid.errors import InputError
from sysid.regressor.pivoted_qr import pivoted_qr
from sysid.regressor.regressor import Regressor

__all__ = ["BaseParameters", "base_parameters", "random_states", "RANK_TOL", "ZERO_COLUMN_RTOL"]

#: A pivoted-QR diagonal below this fraction of the largest (after column equilibration) is zero.
RANK_TOL: float = 1e-9
#: A column whose norm on the UNSCALED regressor is below this fraction of the largest column's is
#: structurally zero (round-off of a parameter no joint sees, e.g. 4.7e-15 against 1e2): it must
#: not be equilibrated to unit length, where it would pass for an independent direction.
ZERO_COLUMN_RTOL: float = 1e-10
#: Coefficients of K smaller than this are printed as zero in combination strings.
_SHOW_TOL: float = 1e-10


@dataclass(frozen=True)
class BaseParameters:
    """The base parameters of a :class:`Regressor`.

    Attributes:
        standard_names: names of the p standard parameters.
        base_index: (r,) indices of the base columns in the standard regressor, ascending.
        dependent_index: (p - r,) the other columns.
        K: (r, p - r) ``Y[:, dependent] = Y[:, base] @ K``.
        E: (r, p) standard→base map, ``beta = E @ phi``.
        condition_number: condition number of the base regressor on the sampled states
            (columns scaled to unit norm), a sanity figure, not the excitation's.
    """

    standard_names: tuple[str, ...]
    base_index: np.ndarray
    dependent_index: np.ndarray
    K: np.ndarray
    E: np.ndarray
    condition_number: float

    def __post_init__(self) -> None:
        p = len(self.standard_names)
        r = len(self.base_index)
        if self.E.shape != (r, p) or self.K.shape != (r, p - r):
            raise InputError(f"inconsistent base parameters: E {self.E.shape}, K {self.K.shape}, r={r}, p={p}")

    @property
    def rank(self) -> int:
        """Number of base parameters r."""
        return len(self.base_index)

    @property
    def names(self) -> tuple[str, ...]:
        """Name of each base parameter: its base column's standard name."""
        return tuple(self.standard_names[i] for i in self.base_index)

    def combinations(self) -> tuple[str, ...]:
        """Each base parameter as a readable combination, e.g. ``"l1.Izz + 0.09*l2.m"``."""
        out = []
        for row, i in enumerate(self.base_index):
            terms = [self.standard_names[i]]
            for col, j in enumerate(self.dependent_index):
                c = self.K[row, col]
                if abs(c) > _SHOW_TOL:
                    terms.append(f"{'+' if c > 0 else '-'} {abs(c):.6g}*{self.standard_names[j]}")
            out.append(" ".join(terms))
        return tuple(out)

    def null_space(self) -> np.ndarray:
        """(p, p - r) a basis of the directions the data cannot see (``E @ N = 0``): each dependent
        parameter's unit vector, with ``-K``'s column on the base parameters."""
        out = np.zeros((len(self.standard_names), len(self.dependent_index)))
        out[self.base_index] = -self.K
        out[self.dependent_index] = np.eye(len(self.dependent_index))
        return out

    def to_base(self, phi: np.ndarray) -> np.ndarray:
        """Base parameters beta (r,) of standard parameters phi (p,)."""
        return self.E @ np.asarray(phi, dtype=float)

    def reduce(self, y: np.ndarray) -> np.ndarray:
        """The base regressor: the base columns of a standard regressor (..., p) -> (..., r)."""
        return np.asarray(y)[..., self.base_index]

    def to_dict(self) -> dict:
        """JSON-friendly form: names, combinations and the map E (row-major lists)."""
        return {"names": list(self.names), "combinations": list(self.combinations()),
                "base_index": self.base_index.tolist(), "E": self.E.tolist()}


def random_states(regressor: Regressor, n_samples: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Random joint states for rank analysis.

    Positions uniform within the joint limits (±π where a limit is infinite), velocities and
    accelerations standard normal (rad/s, rad/s²).

    Returns:
        q, dq, ddq, each of shape (n_samples, n).
    """
    rng = np.random.default_rng(seed)
    lim = regressor.robot.limit_arrays()
    lo = np.where(np.isfinite(lim["lower"]), lim["lower"], -np.pi)
    hi = np.where(np.isfinite(lim["upper"]), lim["upper"], np.pi)
    n = regressor.n_joints
    q = rng.uniform(lo, hi, size=(n_samples, n))
    dq = rng.standard_normal((n_samples, n))
    ddq = rng.standard_normal((n_samples, n))
    return q, dq, ddq


def base_parameters(regressor: Regressor, n_samples: int | None = None, seed: int = 0) -> BaseParameters:
    """Find the base parameters of a regressor by pivoted QR on random states.

    Args:
        regressor: the standard regressor.
        n_samples: number of random states; default max(200, 4·p/n).
        seed: seed of the random states (the result does not depend on it for generic states).
    """
    p = regressor.n_params
    n = regressor.n_joints
    n_samples = n_samples or max(200, 4 * p // max(n, 1))
    w = regressor.stacked(*random_states(regressor, n_samples, seed))
    scale = np.linalg.norm(w, axis=0)
    nonzero = scale > ZERO_COLUMN_RTOL * float(np.max(scale, initial=0.0))
    wn = np.zeros_like(w)
    wn[:, nonzero] = w[:, nonzero] / scale[nonzero]
    diag, perm = _cached_pivoted_qr(wn)  # LAPACK's geqp3 pivots, in numpy (no scipy import on the fit path)
    diag = np.abs(diag)
    rank = int(np.sum(diag > RANK_TOL * diag[0]))
    base = np.sort(perm[:rank])
    others = np.ones(p, dtype=bool)
    others[base] = False
    dependent = np.flatnonzero(others)  # setdiff1d, without its np.unique pulling in numpy.ma (15-40 ms)
    w_base = w[:, base]
    k_mat, *_ = np.linalg.lstsq(w_base, w[:, dependent], rcond=None)
    k_mat[np.abs(k_mat) < _SHOW_TOL] = 0.0
    e_mat = np.zeros((rank, p))
    e_mat[:, base] = np.eye(rank)
    e_mat[:, dependent] = k_mat
    cond = float(np.linalg.cond(w_base / np.linalg.norm(w_base, axis=0)))
    return BaseParameters(tuple(regressor.names), base, dependent, k_mat, e_mat, cond)


def _cached_pivoted_qr(wn: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`pivoted_qr` of ``wn``, kept in the kernel cache under the hash of its bytes.

    The factorisation is a Python loop over the columns (30-40 ms for a 7-joint arm, 4 % of a
    whole CSV-to-params job); its result depends only on ``wn``, the regressor at the seeded
    random states, so an entry named by ``wn``'s sha256 is exact for any robot, URDF or friction
    set that gives the same matrix, and stale for none. A cache that cannot be read or written
    costs the factorisation, nothing else.
    """
    import hashlib
    import json

    from sysid.atomic import atomic_write_text
    from sysid.errors import SysidError
    from sysid.regressor.kernel import cache_folder

    wn = np.ascontiguousarray(wn, dtype=float)
    digest = hashlib.sha256(repr(wn.shape).encode() + wn.tobytes()).hexdigest()[:32]
    try:
        entry = cache_folder() / f"pivots_{digest}.json"
    except OSError:
        return pivoted_qr(wn)
    try:
        saved = json.loads(entry.read_text(encoding="utf-8"))
        diag, perm = np.array(saved["diag"], dtype=float), np.array(saved["perm"], dtype=np.intp)
        if diag.shape == (min(wn.shape),) and sorted(perm.tolist()) == list(range(wn.shape[1])):
            return diag, perm
    except (OSError, ValueError, KeyError, TypeError):
        pass
    diag, perm = pivoted_qr(wn)
    try:  # floats as their repr: exact
        atomic_write_text(entry, json.dumps({"diag": diag.tolist(), "perm": perm.tolist()}))
    except (OSError, SysidError):
        pass
    return diag, perm
