"""The CasADi callbacks of the excitation optimiser: spectral objective, torque constraint, iteration recorder.

CasADi has no symbolic eigensolver for an r × r matrix with r ≈ 50, so the objective
— a smooth function of the eigenvalues of the normalised information matrix A_n — is a
``casadi.Callback`` that eigen-decomposes A_n with numpy and returns the exact gradient.
It is built from spectral sums ``S_p(A) = Σ_k λ_k^p``, whose gradient is
``p Σ_k λ_k^(p−1) v_k v_kᵀ`` and which are smooth even where eigenvalues coincide::

    F(A) = ½ [ (1/p) log S_p(A)  +  (1/p) log S_−p(A) ]

F is an upper bound of ``log κ(W_n) = ½ log(λ_max/λ_min)``, tight to ``(log r)/p``.

The torque constraint is a Callback too, so that its Jacobian is assembled by the chain rule
from per-sample partials (see :func:`torque_constraint`). The iteration recorder keeps every
IPOPT iterate (objective, constraint violation, x, time) and asks IPOPT to stop at a
wall-clock deadline. CasADi is passed in by the caller (imported lazily there); nothing here
imports it at module level.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

__all__ = ["spectral_objective", "objective_callback", "iteration_recorder", "torque_constraint", "dense_callback"]


def spectral_objective(info_n: np.ndarray, sharpness: float) -> tuple[float, np.ndarray]:
    """The smooth surrogate of log κ and its gradient with respect to A_n.

    Args:
        info_n: (r, r) normalised information matrix A_n (symmetric positive definite).
        sharpness: p; ``math.inf`` gives log κ itself (gradient of the simple extreme eigenvalues).

    Returns:
        (value ≈ log κ(W_n), (r, r) gradient).
    """
    lam, vec = np.linalg.eigh(0.5 * (info_n + info_n.T))
    lam = np.maximum(lam, 1e-300)
    log_lam = np.log(lam)
    if math.isinf(sharpness):
        value = 0.5 * (log_lam[-1] - log_lam[0])
        weights = np.zeros_like(lam)
        weights[-1], weights[0] = 0.5 / lam[-1], -0.5 / lam[0]
    else:
        p = float(sharpness)
        hi = np.exp(p * (log_lam - log_lam[-1]))
        lo = np.exp(-p * (log_lam - log_lam[0]))
        value = 0.5 * ((log_lam[-1] + math.log(hi.sum()) / p) - (log_lam[0] - math.log(lo.sum()) / p))
        weights = 0.5 * (hi / hi.sum() - lo / lo.sum()) / lam
    return float(value), (vec * weights) @ vec.T


def objective_callback(ca: Any, r: int, sharpness: float) -> Any:
    """CasADi Callbacks for the surrogate objective and its Jacobian (kept alive together)."""

    class _Gradient(ca.Callback):
        def __init__(self, name: str, opts: dict) -> None:
            ca.Callback.__init__(self)
            self.construct(name, opts)

        def get_n_in(self) -> int:
            return 2

        def get_n_out(self) -> int:
            return 1

        def get_sparsity_in(self, i: int) -> Any:
            return ca.Sparsity.dense(r, r) if i == 0 else ca.Sparsity.dense(1, 1)

        def get_sparsity_out(self, i: int) -> Any:
            return ca.Sparsity.dense(1, r * r)

        def eval(self, arg: list) -> list:
            _, grad = spectral_objective(np.array(arg[0]), sharpness)
            return [ca.DM(grad.reshape(1, -1, order="F"))]

    class _Objective(ca.Callback):
        def __init__(self) -> None:
            ca.Callback.__init__(self)
            self.jac: Any = None
            self.construct("log_kappa", {"enable_fd": False})

        def get_n_in(self) -> int:
            return 1

        def get_n_out(self) -> int:
            return 1

        def get_sparsity_in(self, i: int) -> Any:
            return ca.Sparsity.dense(r, r)

        def get_sparsity_out(self, i: int) -> Any:
            return ca.Sparsity.dense(1, 1)

        def eval(self, arg: list) -> list:
            value, _ = spectral_objective(np.array(arg[0]), sharpness)
            return [ca.DM(value)]

        def has_jacobian(self) -> bool:
            return True

        def get_jacobian(self, name: str, inames: list, onames: list, opts: dict) -> Any:
            self.jac = _Gradient(name, opts)
            return self.jac

    return _Objective()


def iteration_recorder(ca: Any, n_x: int, n_g: int, history: list, violation: Any, start: float,
                        deadline: float) -> Any:
    """A CasADi iteration callback: records (objective, violation, x) and stops IPOPT at the deadline."""

    class _Recorder(ca.Callback):
        def __init__(self) -> None:
            ca.Callback.__init__(self)
            self.stopped = False
            self.construct("iterations", {})

        def get_n_in(self) -> int:
            return ca.nlpsol_n_out()

        def get_n_out(self) -> int:
            return 1

        def get_name_in(self, i: int) -> str:
            return ca.nlpsol_out(i)

        def get_name_out(self, i: int) -> str:
            return "ret"

        def get_sparsity_in(self, i: int) -> Any:
            name = ca.nlpsol_out(i)
            if name == "f":
                return ca.Sparsity.scalar()
            if name in ("x", "lam_x"):
                return ca.Sparsity.dense(n_x, 1)
            if name in ("g", "lam_g"):
                return ca.Sparsity.dense(n_g, 1)
            return ca.Sparsity(0, 0)

        def eval(self, arg: list) -> list:
            names = ca.nlpsol_out()
            gv = np.array(arg[names.index("g")]).ravel()
            history.append((float(arg[names.index("f")]), violation(gv), np.array(arg[names.index("x")]).ravel(),
                            time.perf_counter() - start))
            if time.perf_counter() > deadline:
                self.stopped = True
                return [1]  # non-zero: ask IPOPT to stop
            return [0]

    return _Recorder()


def torque_constraint(ca: Any, values: Any, partials: Any, bases: tuple[np.ndarray, np.ndarray, np.ndarray],
                      n: int) -> Any:
    """The nominal joint torques on the grid as a CasADi Callback with an exact, cheap Jacobian.

    Each sample's torque depends on that sample's (q, q̇, q̈) only, and those are linear in the
    decision variables: ``dτ_k/dx = ∂τ/∂q(k)·Bq[k] + ∂τ/∂q̇(k)·Bdq[k] + ∂τ/∂q̈(k)·Bddq[k]``.
    The per-sample partials are analytic (pinocchio's RNEA derivatives, see
    :func:`sysid.excitation.limits.nominal_torque_partials`); the chain rule is one numpy
    contraction. Measured for a random 6-DOF chain on a 241-sample grid: CasADi's own
    differentiation of the symbolic torque took ~490 ms per Jacobian, a symbolic per-sample
    Jacobian ~50 ms, pinocchio's analytic derivatives ~1 ms.

    Args:
        ca: the casadi module.
        values: ``(q, dq, ddq) -> τ``, each (M, n) [rad, rad/s, rad/s², N·m].
        partials: ``(q, dq, ddq) -> (τ, ∂τ/∂q, ∂τ/∂q̇, ∂τ/∂q̈)``, τ (M, n), the others (M, n, n)
            with entry [k, i, j] = ∂τ_i/∂(·)_j at sample k.
        bases: Bq, Bdq, Bddq, each (M, 2N + 1), from :func:`sysid.excitation.window.trajectory_basis`.
        n: number of joints.

    Returns:
        A Callback ``x (n(2N+1),) -> τ (n·M,)``, joint-major (entry ``i·M + k`` is joint i at sample k);
        x is joint-major too (entry ``i·(2N+1) + c`` is coefficient c of joint i).
    """
    bq, bdq, bddq = (np.asarray(b, dtype=float) for b in bases)
    m, n_c = bq.shape

    def states(xv: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        c = np.array(xv).reshape(n, n_c).T  # (2N + 1, n)
        return bq @ c, bdq @ c, bddq @ c  # each (M, n)

    def jacobian(xv: Any) -> np.ndarray:
        _, jq, jv, ja = partials(*states(xv))
        jac = (np.einsum("kij,kc->ikjc", jq, bq) + np.einsum("kij,kc->ikjc", jv, bdq)
               + np.einsum("kij,kc->ikjc", ja, bddq))
        return jac.reshape(n * m, n * n_c)

    return dense_callback(ca, "nominal_torque", n * n_c, n * m,
                          lambda xv: np.asarray(values(*states(xv))).T.reshape(-1), jacobian)


def dense_callback(ca: Any, name: str, n_x: int, n_out: int, value: Any, jacobian: Any) -> Any:
    """A CasADi Callback ``x (n_x,) -> y (n_out,)`` whose Jacobian is another Callback (both dense).

    Args:
        ca: the casadi module.
        name: the function's name.
        n_x, n_out: input and output sizes.
        value: ``x (n_x,) -> y (n_out,)`` (numpy).
        jacobian: ``x (n_x,) -> ∂y/∂x (n_out, n_x)`` (numpy).
    """

    class _Jacobian(ca.Callback):
        def __init__(self, jname: str, opts: dict) -> None:
            ca.Callback.__init__(self)
            self.construct(jname, opts)

        def get_n_in(self) -> int:
            return 2

        def get_n_out(self) -> int:
            return 1

        def get_sparsity_in(self, i: int) -> Any:
            return ca.Sparsity.dense(n_x, 1) if i == 0 else ca.Sparsity.dense(n_out, 1)

        def get_sparsity_out(self, i: int) -> Any:
            return ca.Sparsity.dense(n_out, n_x)

        def eval(self, arg: list) -> list:
            return [ca.DM(jacobian(np.array(arg[0]).ravel()))]

    class _Function(ca.Callback):
        def __init__(self) -> None:
            ca.Callback.__init__(self)
            self.jac: Any = None
            self.construct(name, {"enable_fd": False})

        def get_n_in(self) -> int:
            return 1

        def get_n_out(self) -> int:
            return 1

        def get_sparsity_in(self, i: int) -> Any:
            return ca.Sparsity.dense(n_x, 1)

        def get_sparsity_out(self, i: int) -> Any:
            return ca.Sparsity.dense(n_out, 1)

        def eval(self, arg: list) -> list:
            return [ca.DM(np.asarray(value(np.array(arg[0]).ravel()), dtype=float).reshape(-1))]

        def has_jacobian(self) -> bool:
            return True

        def get_jacobian(self, jname: str, inames: list, onames: list, opts: dict) -> Any:
            self.jac = _Jacobian(jname, opts)
            return self.jac

    return _Function()
