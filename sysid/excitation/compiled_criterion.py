"""The optimiser's criterion and torque constraint, with exact gradients, through compiled C kernels.

The excitation optimiser (:mod:`sysid.excitation.optimize`) evaluates, many times per IPOPT
iteration, the same few functions of the decision vector x (the per-joint Fourier coefficients
``[a, b, q0]``) on a time grid of M samples. Positions, velocities and accelerations are linear
in x (``q = Bq·C`` with C the (2N + 1, n) coefficients, :func:`sysid.excitation.window.trajectory_basis`),
so everything reduces to per-sample functions of (q, q̇, q̈) and their derivatives:

* ``Y_b(q, q̇, q̈)`` (n, r): the base regressor of one sample (the base columns of
  :class:`sysid.regressor.symbolic.SymbolicRegressor`, the same Newton–Euler algebra as
  pinocchio's regressor, checked to 1e-9 when built);
* the reverse-mode product ``Σ_ij Ȳ_ij ∂Y_ij/∂(q, q̇, q̈)`` (3n,) for an adjoint Ȳ (n, r) — the
  gradient of any function of the stacked regressor in one pass per sample;
* the nominal torque ``τ = Y·φ + I_a·q̈`` (n,) with its Jacobian ``∂τ/∂(q, q̇, q̈)`` (n, 3n).

CasADi writes the three as C (:class:`casadi.CodeGenerator`), the system compiler builds them
with a loop over samples (:func:`sysid.regressor.kernel.build_shared_library`: cached by the
hash of the source, so each robot compiles once per machine), and ``ctypes`` calls the loops.

**Objective.** With sample weights w_k (how many exported samples a grid sample stands for),
the information matrix is ``A = Σ_k w_k Y_kᵀ Y_k``, its normalised form ``A_n = D A D`` with
``D = diag(A)^(-1/2)`` (unit-norm columns, :mod:`sysid.excitation.criteria`) and the criterion
``F(A_n)`` the smooth spectral surrogate of log κ (:func:`sysid.excitation.callbacks.spectral_objective`,
gradient G = ∂F/∂A_n). The chain rule, written out:

    ∂F/∂A   = D G D − diag(d_i² (G A_n)_ii)          (the normalisation's own derivative)
    ∂F/∂Y_k = 2 w_k Y_k ∂F/∂A
    ∂F/∂C   = Bqᵀ q̄ + Bq̇ᵀ q̇̄ + Bq̈ᵀ q̈̄                 (q̄_k, q̇̄_k, q̈̄_k: the reverse products of ∂F/∂Y_k)

One evaluation of F and its exact gradient costs one forward and one reverse sweep over the
grid plus an r × r eigen-decomposition; a test checks the gradient against finite differences.
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from sysid.errors import ModelError
from sysid.excitation.callbacks import spectral_objective

if TYPE_CHECKING:  # pragma: no cover
    from sysid.regressor.base import BaseParameters
    from sysid.regressor.regressor import Regressor

__all__ = ["CompiledCriterion", "compiled_criterion", "objective_and_gradient"]

#: Largest error of the compiled base regressor against pinocchio on probe states, relative to max |Y|.
_CHECK_TOL = 1e-9

_LOOP = r"""
int NAME_batch(long long count, IN_ARGS, OUT_ARGS) {
  casadi_int sz_arg, sz_res, sz_iw, sz_w;
  NAME_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  const double** arg = (const double**) malloc(sizeof(double*) * (sz_arg > N_IN ? sz_arg : N_IN));
  double** res = (double**) malloc(sizeof(double*) * (sz_res > N_OUT ? sz_res : N_OUT));
  casadi_int* iw = (casadi_int*) malloc(sizeof(casadi_int) * (sz_iw > 0 ? sz_iw : 1));
  double* w = (double*) malloc(sizeof(double) * (sz_w > 0 ? sz_w : 1));
  int flag = (arg && res && iw && w) ? 0 : -1;
  for (long long k = 0; k < count && !flag; ++k) {
    SET_ARGS
    flag = NAME(arg, res, iw, w, 0);
  }
  free(arg); free(res); free(iw); free(w);
  return flag;
}
"""


def _loop(name: str, in_sizes: list[int], out_sizes: list[int]) -> str:
    """C of ``NAME_batch(count, in0.., out0..)``: the CasADi function NAME on ``count`` samples laid end to end."""
    ins = ", ".join(f"const double* i{j}" for j in range(len(in_sizes)))
    outs = ", ".join(f"double* o{j}" for j in range(len(out_sizes)))
    sets = " ".join([f"arg[{j}] = i{j} + k * {s};" for j, s in enumerate(in_sizes)]
                    + [f"res[{j}] = o{j} + k * {s};" for j, s in enumerate(out_sizes)])
    return (_LOOP.replace("IN_ARGS", ins).replace("OUT_ARGS", outs).replace("SET_ARGS", sets)
            .replace("N_IN", str(len(in_sizes))).replace("N_OUT", str(len(out_sizes))).replace("NAME", name))


def _functions(regressor: Regressor, base: BaseParameters) -> list:
    """The three per-sample CasADi Functions (SX inside)."""
    import casadi as ca

    from sysid.regressor.symbolic import SymbolicRegressor

    sym = SymbolicRegressor(regressor.robot, regressor.friction)
    n, r = regressor.n_joints, base.rank
    q, dq, ddq = (ca.SX.sym(s, n) for s in ("q", "dq", "ddq"))
    state = ca.vertcat(q, dq, ddq)
    y_full = ca.horzcat(sym.inertial(q, dq, ddq), sym.friction_columns(q, dq, ddq))
    y_base = y_full[:, [int(k) for k in base.base_index]]
    y_bar = ca.SX.sym("ybar", n, r)
    adjoint = ca.gradient(ca.sum1(ca.sum2(y_base * y_bar)), state)
    tau = y_full @ ca.DM(regressor.nominal()) + ca.DM(regressor.armature_known()) * ddq
    return [ca.Function("exc_y", [q, dq, ddq], [ca.densify(y_base)]),
            ca.Function("exc_ybar", [q, dq, ddq, y_bar], [ca.densify(adjoint)]),
            ca.Function("exc_tau", [q, dq, ddq], [ca.densify(tau), ca.densify(ca.jacobian(tau, state))])]


def _source(functions: list, n: int, r: int) -> str:
    """C source of the three per-sample functions and their loops."""
    import casadi as ca

    gen = ca.CodeGenerator("sysid_excite.c", {"with_header": False, "casadi_real": "double",
                                              "casadi_int": "long long"})
    for fn in functions:
        gen.add(fn)
    return ("#include <stdlib.h>\n" + gen.dump() + _loop("exc_y", [n, n, n], [n * r])
            + _loop("exc_ybar", [n, n, n, n * r], [3 * n]) + _loop("exc_tau", [n, n, n], [n, 3 * n * n]))


@dataclass(frozen=True, eq=False)
class CompiledCriterion:
    """The loaded kernels of one robot, friction model and base: per-sample Y_b, its adjoint, τ and ∂τ.

    Attributes:
        n_joints: n.
        rank: r, the number of base parameters.
        library: the loaded shared library (ctypes).
    """

    n_joints: int
    rank: int
    library: ctypes.CDLL | None
    functions: dict | None = None

    def _call(self, name: str, inputs: list[np.ndarray], out_widths: list[int]) -> list[np.ndarray]:
        count = inputs[0].shape[0]
        args = [np.ascontiguousarray(a, dtype=np.float64) for a in inputs]
        if self.library is None:  # no C compiler: CasADi's virtual machine, same expressions, slower
            fn = self.functions[name]
            # per sample a column-major (rows, cols) block; map() lays the samples side by side
            mats = [a.reshape(count, fn.size_in(i)[1], fn.size_in(i)[0]).transpose(2, 0, 1)
                    .reshape(fn.size_in(i)[0], -1) for i, a in enumerate(args)]
            outs = fn.map(count)(*mats)
            outs = outs if isinstance(outs, (list, tuple)) else [outs]
            return [np.array(o).reshape(fn.size_out(i)[0], count, fn.size_out(i)[1]).transpose(1, 2, 0)
                    .reshape(count, -1) for i, o in enumerate(outs)]
        outs = [np.empty((count, w)) for w in out_widths]
        fn = getattr(self.library, f"{name}_batch")
        fn.restype = ctypes.c_int
        pointer = ctypes.POINTER(ctypes.c_double)
        if fn(ctypes.c_longlong(count), *[a.ctypes.data_as(pointer) for a in args + outs]) != 0:
            raise ModelError(f"compiled excitation kernel {name} failed; set SYSID_REGRESSOR_KERNEL=pinocchio")
        return outs

    def base_regressor(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """Y_b per sample, (M, n, r), from (M, n) states [rad, rad/s, rad/s²]."""
        n, r = self.n_joints, self.rank
        (y,) = self._call("exc_y", [q, dq, ddq], [n * r])
        return y.reshape(-1, r, n).transpose(0, 2, 1)  # CasADi writes each (n, r) column-major

    def adjoint(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray, y_bar: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``Σ_ij Ȳ_ij ∂Y_ij/∂(q, q̇, q̈)`` per sample: three (M, n) arrays, for Ȳ (M, n, r)."""
        n = self.n_joints
        (g,) = self._call("exc_ybar", [q, dq, ddq, np.asarray(y_bar).transpose(0, 2, 1).reshape(len(q), -1)],
                          [3 * n])
        return g[:, :n], g[:, n:2 * n], g[:, 2 * n:]

    def torque(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Nominal τ (M, n) [N·m] and ∂τ/∂(q, q̇, q̈) (M, n, 3n), entry [k, i, j] = ∂τ_i/∂state_j."""
        n = self.n_joints
        tau, jac = self._call("exc_tau", [q, dq, ddq], [n, 3 * n * n])
        return tau, jac.reshape(-1, 3 * n, n).transpose(0, 2, 1)


def compiled_criterion(regressor: Regressor, base: BaseParameters) -> CompiledCriterion:
    """Build (or load from the cache) the kernels of a regressor and its base, checked against pinocchio.

    ``SYSID_REGRESSOR_KERNEL`` (:mod:`sysid.regressor.kernel`) applies: ``auto`` compiles when a C
    compiler works and otherwise evaluates the same CasADi expressions in CasADi's virtual
    machine (slower, same numbers to rounding); ``pinocchio`` never compiles; ``compiled`` fails
    without a compiler.

    Raises:
        ModelError: with ``compiled``, no kernel; or a kernel that disagrees with pinocchio.
    """
    from sysid.regressor.base import random_states
    from sysid.regressor.kernel import backend_setting, build_shared_library

    functions = _functions(regressor, base)
    if backend_setting() == "pinocchio":  # the user asked for no compiled code
        kernels = CompiledCriterion(regressor.n_joints, base.rank, None, {f.name(): f for f in functions})
        name = "casadi"
    else:
        try:
            path = build_shared_library(_source(functions, regressor.n_joints, base.rank))
        except ModelError:
            if backend_setting() == "compiled":
                raise
            path = None
        kernels = CompiledCriterion(regressor.n_joints, base.rank, None if path is None else ctypes.CDLL(str(path)),
                                    {f.name(): f for f in functions})
        name = "casadi" if path is None else path.name
    q, dq, ddq = random_states(regressor, 8, seed=4243)
    want = base.reduce(regressor.matrix(q, dq, ddq))
    got = kernels.base_regressor(q, dq, ddq)
    tau, _ = kernels.torque(q, dq, ddq)
    scale = max(float(np.max(np.abs(want))), 1e-300)
    tau_want = regressor.torque(q, dq, ddq, regressor.nominal())
    if not (np.max(np.abs(got - want)) <= _CHECK_TOL * scale
            and np.max(np.abs(tau - tau_want)) <= _CHECK_TOL * max(float(np.max(np.abs(tau_want))), 1e-300)):
        raise ModelError(f"excitation kernel {name} disagrees with pinocchio; "
                         "set SYSID_REGRESSOR_KERNEL=pinocchio")
    return kernels


def objective_and_gradient(kernels: CompiledCriterion, bases: tuple[np.ndarray, np.ndarray, np.ndarray],
                           weight: np.ndarray, x: np.ndarray, sharpness: float) -> tuple[float, np.ndarray]:
    """The surrogate of log κ on the grid and its exact gradient with respect to x.

    Args:
        kernels: the compiled kernels.
        bases: Bq, Bdq, Bddq, each (M, 2N + 1).
        weight: (M,) sample weights [1].
        x: (n·(2N + 1),) decision vector, joint-major (entry ``i·(2N+1) + c`` is coefficient c of joint i).
        sharpness: p of the surrogate (``math.inf``: log κ itself).

    Returns:
        (F ≈ log κ, ∂F/∂x (n·(2N + 1),)).
    """
    bq, bdq, bddq = bases
    n = kernels.n_joints
    c = np.asarray(x, dtype=float).reshape(n, -1).T  # (2N + 1, n)
    q, dq, ddq = bq @ c, bdq @ c, bddq @ c
    y = kernels.base_regressor(q, dq, ddq)  # (M, n, r)
    w_rows = (np.sqrt(weight)[:, None, None] * y).reshape(-1, kernels.rank)  # the stacked W (M·n, r)
    info = w_rows.T @ w_rows
    d = 1.0 / np.sqrt(np.diag(info))
    info_n = info * np.outer(d, d)
    value, g = spectral_objective(info_n, sharpness)
    h = g * np.outer(d, d)
    h[np.diag_indices_from(h)] -= d**2 * np.einsum("ij,ij->i", g, info_n)
    y_bar = 2.0 * np.sqrt(weight)[:, None, None] * (w_rows @ h).reshape(y.shape)
    aq, adq, addq = kernels.adjoint(q, dq, ddq, y_bar)
    grad = bq.T @ aq + bdq.T @ adq + bddq.T @ addq  # (2N + 1, n)
    return value, grad.T.reshape(-1)
