"""A compiled kernel of the compact regressor: CasADi code generation of the symbolic regressor.

:meth:`sysid.regressor.Regressor.compact` needs, per sample, only the entries of its layout
(310 of 1728 for 12-joint ever6). Calling pinocchio once per sample from Python costs the call
itself (about 5 µs on the reference machine: argument conversion, a fresh (n, 10·n) result)
plus copying the entries out. Instead, the entries are written as one CasADi expression
(:class:`sysid.regressor.symbolic.SymbolicRegressor`, the same recursive Newton–Euler algebra),
CasADi generates C for it, the system C compiler builds it (``-O2``, about 0.5 s) with a loop
over samples, and ``ctypes`` calls that loop on the whole window at once — about 0.8 µs per
sample, writing straight into the compact array.

Safety: a kernel is used only after it reproduced the pinocchio entries on random states to
1e-9 relative (measured 3e-16). Kernels are cached by the hash of their C source in
``$SYSID_CACHE_DIR`` (default ``$XDG_CACHE_HOME/sysid/kernels`` or ``~/.cache/sysid/kernels``),
written atomically, so processes and Dask workers of one machine compile once, and robots of
one structure share a kernel (with load-dependent Coulomb friction the nominal inertias are
constants of the source too); an index from the regressor's key (URDF, joints, locks, friction
columns, and the nominal inertias when the load term is present) to its library spares later
processes the 0.4 s of generating the source again.
``sysid models --prepare ROBOT`` builds a robot's kernel ahead of its first fit
(:func:`prepare_kernel`).

``SYSID_REGRESSOR_KERNEL`` selects: ``auto`` (default: compiled when a C compiler works, else
pinocchio), ``pinocchio`` (never compile) or ``compiled`` (fail with :class:`ModelError` when no
kernel can be built). CasADi is imported only here, when a kernel's source is generated.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import sysconfig
import tempfile
import threading
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from sysid.errors import InputError, ModelError

if TYPE_CHECKING:  # pragma: no cover
    from sysid.regressor.regressor import Regressor

__all__ = ["Kernel", "backend_setting", "build_shared_library", "cache_folder", "compiled_kernel", "kernel_cache_dir",
           "prepare_kernel", "prepare_robot_kernel"]

#: Largest error of a kernel against pinocchio on the probe states, relative to max |Y|.
_CHECK_TOL = 1e-9
_LOCK = threading.Lock()
_LOADED: dict[str, Kernel | None] = {}  # regressor key -> kernel (None: unavailable)

_LOOP = r"""
#include <stdlib.h>
int sysid_batch(long long count, const double* q, const double* dq, const double* ddq, double* out) {
  casadi_int sz_arg, sz_res, sz_iw, sz_w;
  sysid_y_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  const double** arg = (const double**) malloc(sizeof(double*) * (sz_arg > 3 ? sz_arg : 3));
  double** res = (double**) malloc(sizeof(double*) * (sz_res > 1 ? sz_res : 1));
  casadi_int* iw = (casadi_int*) malloc(sizeof(casadi_int) * (sz_iw > 0 ? sz_iw : 1));
  double* w = (double*) malloc(sizeof(double) * (sz_w > 0 ? sz_w : 1));
  int flag = (arg && res && iw && w) ? 0 : -1;
  for (long long k = 0; k < count && !flag; ++k) {
    arg[0] = q + k * NJOINTS; arg[1] = dq + k * NJOINTS; arg[2] = ddq + k * NJOINTS; res[0] = out + k * NNZ;
    flag = sysid_y(arg, res, iw, w, 0);
  }
  free(arg); free(res); free(iw); free(w);
  return flag;
}
"""


def backend_setting() -> str:
    """``SYSID_REGRESSOR_KERNEL``: auto, pinocchio or compiled.

    Raises:
        InputError: another value.
    """
    value = os.environ.get("SYSID_REGRESSOR_KERNEL", "auto").strip().lower() or "auto"
    if value not in ("auto", "pinocchio", "compiled"):
        raise InputError(f"SYSID_REGRESSOR_KERNEL must be auto, pinocchio or compiled, got {value!r}")
    return value


def kernel_cache_dir() -> Path:
    """Where compiled kernels are kept."""
    if os.environ.get("SYSID_CACHE_DIR"):
        return Path(os.environ["SYSID_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "sysid" / "kernels"


class Kernel:
    """A loaded kernel: ``kernel(q, dq, ddq, out)`` fills out (N, nnz) from (N, n) states.

    Attributes:
        path: the shared library.
        n_joints, nnz: input width and output width.
    """

    def __init__(self, path: Path, n_joints: int, nnz: int) -> None:
        self.path, self.n_joints, self.nnz = path, n_joints, nnz
        self._lib = ctypes.CDLL(str(path))
        self._fn = self._lib.sysid_batch
        self._fn.restype = ctypes.c_int
        array = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
        self._fn.argtypes = [ctypes.c_longlong, array, array, array, array]

    def __call__(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray, out: np.ndarray) -> np.ndarray:
        args = [np.ascontiguousarray(a, dtype=np.float64) for a in (q, dq, ddq)]
        if any(a.shape != (out.shape[0], self.n_joints) for a in args) or out.shape[1] != self.nnz:
            raise InputError(f"kernel needs (N, {self.n_joints}) states and an (N, {self.nnz}) output")
        if self._fn(out.shape[0], *args, out) != 0:
            raise ModelError(f"compiled regressor kernel {self.path.name} failed; set SYSID_REGRESSOR_KERNEL=pinocchio")
        return out


def _source(regressor: Regressor) -> str:
    """C source of the kernel: the layout's entries of the symbolic regressor, and the loop."""
    import casadi as ca

    from sysid.regressor.symbolic import SymbolicRegressor

    sym = SymbolicRegressor(regressor.robot, regressor.friction)
    n = regressor.n_joints
    q, dq, ddq = (ca.SX.sym(name, n) for name in ("q", "dq", "ddq"))
    y = ca.horzcat(sym.inertial(q, dq, ddq), sym.friction_columns(q, dq, ddq))
    lay = regressor.layout
    z = ca.vertcat(*[y[j, int(c)] for j in range(n) for c in lay.columns[j]])
    gen = ca.CodeGenerator("sysid_y.c", {"with_header": False, "casadi_real": "double", "casadi_int": "long long"})
    gen.add(ca.Function("sysid_y", [q, dq, ddq], [z]))
    return gen.dump() + _LOOP.replace("NJOINTS", str(n)).replace("NNZ", str(lay.nnz))


def _compiler() -> str | None:
    for name in (os.environ.get("CC"), sysconfig.get_config_var("CC"), "cc", "gcc", "clang"):
        if name and shutil.which(name.split()[0]):
            return name
    return None


def cache_folder() -> Path:
    """The cache folder, created (:func:`kernel_cache_dir`, else a per-user temporary one when that is not writable)."""
    folder = kernel_cache_dir()
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        folder = Path(tempfile.gettempdir()) / f"sysid-kernels-{os.getuid() if hasattr(os, 'getuid') else 0}"
        folder.mkdir(parents=True, exist_ok=True)
    return folder


def _indexed(key: str) -> Path | None:
    """The library a regressor key was built into before (its index entry), if it is still there.

    Generating the C source costs 0.4 s for a 7-joint arm, every process: the source's hash
    names the library, so without the index a cached kernel still paid for its source.
    """
    try:
        name = (cache_folder() / f"index_{key[:32]}.txt").read_text(encoding="utf-8").strip()
    except OSError:
        return None
    path = cache_folder() / name
    return path if name.startswith("sysid_y_") and path.is_file() else None


def _index(key: str, path: Path) -> None:
    """Remember which library a regressor key uses (atomically; a failure only costs the next process 0.4 s)."""
    entry = cache_folder() / f"index_{key[:32]}.txt"
    try:
        with tempfile.NamedTemporaryFile("w", dir=entry.parent, delete=False, suffix=".tmp") as tmp:
            tmp.write(path.name)
        os.replace(tmp.name, entry)
    except OSError:
        pass


def _build(source: str) -> Path:
    """The shared library of a source, from the cache or compiled into it (atomically).

    Libraries are named by the source's hash, so robots of the same structure (the same
    kinematics, joints and friction columns, whatever their inertias) share one.
    """
    digest = hashlib.sha256(source.encode()).hexdigest()[:24]
    folder = cache_folder()
    target = folder / f"sysid_y_{digest}.so"
    if target.is_file():
        return target
    compiler = _compiler()
    if compiler is None:
        raise ModelError("no C compiler found to build the regressor kernel (set CC, or "
                         "SYSID_REGRESSOR_KERNEL=pinocchio)")
    with tempfile.TemporaryDirectory(dir=folder) as tmp:
        c_file, so_file = Path(tmp) / "kernel.c", Path(tmp) / "kernel.so"
        c_file.write_text(source)
        run = subprocess.run([*compiler.split(), "-O2", "-fPIC", "-shared", str(c_file), "-o", str(so_file), "-lm"],
                             capture_output=True, text=True, timeout=300)
        if run.returncode != 0:
            last = (run.stderr.strip().splitlines() or ["unknown error"])[-1]
            raise ModelError(f"C compiler {compiler} could not build the regressor kernel: {last}")
        os.replace(so_file, target)
    return target


def build_shared_library(source: str) -> Path:
    """Compile a C source into a shared library, cached by its hash (see the module docstring).

    Raises:
        ModelError: no C compiler, or it failed.
    """
    return _build(source)


def _key(regressor: Regressor) -> str:
    robot, friction = regressor.robot, regressor.friction
    stribeck = [repr(friction.stribeck_velocity)] if any("fs" in t for t in friction.terms) else []
    # load-dependent Coulomb: the nominal inertias are constants of the kernel's gravity torque
    load = [regressor.nominal()[: regressor.n_inertial].tobytes().hex()] if friction.needs_gravity else []
    parts = [robot.urdf, repr(robot.joints), repr(sorted(robot.locked.items())), repr(friction.terms),
             repr(friction.coulomb_eps), *stribeck, *load, regressor.layout.flat.tobytes().hex()]
    return hashlib.sha256("\x00".join(parts).encode()).hexdigest()


def _checked(regressor: Regressor, kernel: Kernel) -> Kernel:
    """The kernel, if it reproduces the pinocchio entries on random states."""
    from sysid.regressor.base import random_states

    q, dq, ddq = random_states(regressor, 16, seed=4242)
    want = regressor.compact(q, dq, ddq, backend="pinocchio")
    got = kernel(q, dq, ddq, np.empty_like(want))
    if not np.max(np.abs(got - want), initial=0.0) <= _CHECK_TOL * max(float(np.max(np.abs(want))), 1e-300):
        raise ModelError(f"compiled regressor kernel {kernel.path.name} disagrees with pinocchio; "
                         "set SYSID_REGRESSOR_KERNEL=pinocchio")
    return kernel


def compiled_kernel(regressor: Regressor, required: bool = False) -> Callable | None:
    """The compiled kernel of a regressor's compact entries, or None when it cannot be built.

    Args:
        regressor: the regressor (its robot, friction model and layout).
        required: raise instead of returning None.

    Raises:
        ModelError: with ``required``, no kernel (no compiler, unsupported joints, failed check).
    """
    key = _key(regressor)
    with _LOCK:
        if key in _LOADED and (_LOADED[key] is not None or not required):
            return _LOADED[key]
        try:
            kernel = None
            known = _indexed(key)
            if known is not None:
                try:
                    kernel = _checked(regressor, Kernel(known, regressor.n_joints, regressor.layout.nnz))
                except (ModelError, OSError):
                    kernel = None  # a stale or foreign entry: build from the source below
            if kernel is None:
                path = _build(_source(regressor))
                kernel = _checked(regressor, Kernel(path, regressor.n_joints, regressor.layout.nnz))
                _index(key, path)
        except (ModelError, OSError, subprocess.SubprocessError) as exc:
            _LOADED[key] = None
            if required:
                raise ModelError(str(exc).splitlines()[0] if str(exc) else "regressor kernel unavailable") from None
            return None
        _LOADED[key] = kernel
        return kernel


def prepare_kernel(regressor: Regressor) -> dict[str, object]:
    """Build (or find) a regressor's compiled kernel ahead of its first fit (``sysid models --prepare``).

    Returns:
        ``{"library": path, "cached": bool, "seconds": float}``: whether it was already built.

    Raises:
        ModelError: no kernel can be built here (no C compiler, a failed check).
    """
    import time

    started = time.perf_counter()
    before = _indexed(_key(regressor))
    kernel = compiled_kernel(regressor, required=True)
    return {"library": str(kernel.path), "cached": before is not None and before == kernel.path,
            "seconds": round(time.perf_counter() - started, 3)}


def prepare_robot_kernel(robot, friction: str = "viscous,coulomb") -> dict[str, object]:
    """:func:`prepare_kernel` for a robot (RobotSpec) and a comma list of friction terms, the same on every joint.

    Raises:
        InputError: an unknown friction term. ModelError: no kernel can be built here.
    """
    from sysid.regressor.friction import FrictionModel
    from sysid.regressor.regressor import Regressor

    terms = [t.strip() for t in friction.split(",") if t.strip()]
    return prepare_kernel(Regressor(robot, FrictionModel.uniform(robot.joints, terms)))
