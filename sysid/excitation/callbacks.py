"""The excitation criterion's spectral surrogate, and a CasADi callback helper.

The objective of the excitation optimiser (:mod:`sysid.excitation.optimize`) is a smooth function
of the eigenvalues of the normalised information matrix A_n, built from spectral sums
``S_p(A) = Σ_k λ_k^p``, whose gradient is ``p Σ_k λ_k^(p−1) v_k v_kᵀ`` and which are smooth
even where eigenvalues coincide::

    F(A) = ½ [ (1/p) log S_p(A)  +  (1/p) log S_−p(A) ]

F is an upper bound of ``log κ(W_n) = ½ log(λ_max/λ_min)``, tight to ``(log r)/p``;
:func:`spectral_objective` returns it and its exact gradient with respect to A_n (the chain to
the Fourier coefficients is :mod:`sysid.excitation.compiled_criterion`).

:func:`dense_callback` wraps a numpy function and its Jacobian as a CasADi Callback (the
clearance constraint's, :func:`sysid.excitation.clearance_constraint.clearance_callback`).
CasADi is passed in by the caller; nothing here imports it at module level.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["spectral_objective", "dense_callback"]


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
