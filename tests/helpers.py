"""Helpers shared by the tests: a random serial-chain URDF generator."""

from __future__ import annotations

import subprocess

import numpy as np

__all__ = ["assert_one_line_error", "consistent_truth", "random_chain_urdf", "random_rotation", "run_cli",
           "run_main", "smooth_motion", "synthetic_dataset"]


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """A uniformly random rotation matrix (3, 3)."""
    q, r = np.linalg.qr(rng.standard_normal((3, 3)))
    q = q @ np.diag(np.sign(np.diag(r)))
    if np.linalg.det(q) < 0:
        q[:, 0] *= -1
    return q


def random_chain_urdf(n: int, seed: int, continuous: bool = False) -> str:
    """URDF text of a random n-joint serial chain with physically consistent links.

    Joint axes are random unit vectors, joint origins random offsets and orientations,
    link inertias random principal moments obeying the triangle inequality in random axes.
    """
    import pinocchio as pin

    rng = np.random.default_rng(seed)
    parts = ['<?xml version="1.0"?>', f'<robot name="random{n}_{seed}">', '<link name="base"/>']
    parent = "base"
    for i in range(1, n + 1):
        xyz = rng.uniform(-0.3, 0.3, 3)
        rpy = pin.rpy.matrixToRpy(random_rotation(rng))
        axis = rng.standard_normal(3)
        axis /= np.linalg.norm(axis)
        mass = rng.uniform(0.3, 3.0)
        com = rng.uniform(-0.15, 0.15, 3)
        a, b = rng.uniform(0.002, 0.05, 2)
        c = rng.uniform(abs(a - b) + 1e-4, a + b - 1e-4)  # triangle inequality
        rot = random_rotation(rng)
        inertia = rot @ np.diag([a, b, c]) @ rot.T
        kind = "continuous" if continuous and i == n else "revolute"
        parts.append(
            f'<joint name="j{i}" type="{kind}"><parent link="{parent}"/><child link="l{i}"/>'
            f'<origin xyz="{xyz[0]} {xyz[1]} {xyz[2]}" rpy="{rpy[0]} {rpy[1]} {rpy[2]}"/>'
            f'<axis xyz="{axis[0]} {axis[1]} {axis[2]}"/>'
            f'<limit lower="-2.5" upper="2.5" effort="100" velocity="5"/></joint>'
        )
        parts.append(
            f'<link name="l{i}"><inertial><origin xyz="{com[0]} {com[1]} {com[2]}" rpy="0 0 0"/>'
            f'<mass value="{mass}"/><inertia ixx="{inertia[0, 0]}" ixy="{inertia[0, 1]}" ixz="{inertia[0, 2]}" '
            f'iyy="{inertia[1, 1]}" iyz="{inertia[1, 2]}" izz="{inertia[2, 2]}"/></inertial></link>'
        )
        parent = f"l{i}"
    parts.append("</robot>")
    return "\n".join(parts)


def run_cli(*args: str, cwd: str | None = None, timeout: float = 300) -> "subprocess.CompletedProcess[str]":
    """Run the installed CLI (``python -m sysid_cli.app ARGS``) in a subprocess."""
    import sys

    return subprocess.run([sys.executable, "-m", "sysid_cli.app", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=timeout)


def run_main(*args: str, cwd: str | None = None) -> "subprocess.CompletedProcess[str]":
    """``sysid ARGS`` through :func:`sysid_cli.app.main` in this process, its exit code and two
    streams returned as :func:`run_cli` returns them.

    The same command, parsing and error handling as the console script (``sysid`` runs this
    ``main``), without a new interpreter importing numpy, pinocchio and the CLI (0.5-0.8 s a run).
    Use :func:`run_cli` where the process is what is tested: signals, the console script's exit
    code, import time, a killed run, and stdout holding nothing but the output (a C library's
    banner, qpOASES' the first time it solves in a process, reaches an in-process run's stdout
    through casadi's Python stream). A Python warning repeated within one test is shown once.
    """
    import contextlib
    import io

    from sysid_cli.app import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.ExitStack() as stack:
        if cwd is not None:
            stack.enter_context(contextlib.chdir(cwd))
        stack.enter_context(contextlib.redirect_stdout(out))
        stack.enter_context(contextlib.redirect_stderr(err))
        code = main(list(args))
    return subprocess.CompletedProcess(["sysid", *args], code, out.getvalue(), err.getvalue())


def assert_one_line_error(result: "subprocess.CompletedProcess[str]", *fragments: str) -> None:
    """The CLI contract for bad input: exit 2, one error line on stderr (warnings may precede it,
    one line each), no traceback, nothing on stdout."""
    assert result.returncode == 2, (result.returncode, result.stderr)
    lines = [line for line in result.stderr.splitlines() if line.strip() and not line.startswith("sysid: warning:")]
    assert len(lines) == 1, result.stderr
    assert "Traceback" not in result.stderr and result.stdout == ""
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])


def smooth_motion(robot, seconds: float, dt: float, seed: int):
    """A smooth multi-sine motion inside the joint limits: q, dq, ddq of shape (N, n), and t (N,)."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, seconds, dt)
    lim = robot.limit_arrays()
    lo = np.where(np.isfinite(lim["lower"]), lim["lower"], -1.0)
    hi = np.where(np.isfinite(lim["upper"]), lim["upper"], 1.0)
    mid, amp = (lo + hi) / 2, (hi - lo) * 0.3
    n = robot.dof
    q = np.zeros((t.size, n))
    dq = np.zeros_like(q)
    ddq = np.zeros_like(q)
    for f in (0.2, 0.45, 0.7):
        w = 2 * np.pi * f
        phase = rng.uniform(0, 2 * np.pi, n)
        q += amp / 3 * np.sin(w * t[:, None] + phase)
        dq += amp / 3 * w * np.cos(w * t[:, None] + phase)
        ddq -= amp / 3 * w * w * np.sin(w * t[:, None] + phase)
    return t, q + mid, dq, ddq


def synthetic_dataset(robot, phi, seconds: float = 40.0, dt: float = 0.01, noise: float = 0.05, seed: int = 0,
                      friction=None):
    """A Dataset whose torque is exactly Y·phi (+ known armature) plus white noise [N·m]."""
    from sysid.dataset import Dataset
    from sysid.regressor import Regressor

    reg = Regressor(robot, friction)
    t, q, dq, ddq = smooth_motion(robot, seconds, dt, seed)
    rng = np.random.default_rng(seed + 1000)
    tau = reg.torque(q, dq, ddq, phi) + noise * rng.standard_normal(q.shape)
    current = tau / robot.torque_per_amp()
    return Dataset(t=t, q=q, dq=dq, current=current, tau=tau, names=robot.joints, metadata={"robot": robot.name})


def consistent_truth(regressor, seed: int, spread: float = 0.15):
    """Nominal parameters with each link's mass, COM and inertia perturbed, physically consistent."""
    import pinocchio as pin

    rng = np.random.default_rng(seed)
    phi = regressor.nominal().copy()
    for k in range(regressor.n_inertial // 10):
        inertia = pin.Inertia.FromDynamicParameters(phi[10 * k:10 * k + 10])
        mass = inertia.mass * (1 + rng.uniform(-spread, spread))
        com = inertia.lever + rng.uniform(-0.01, 0.01, 3)
        ic = inertia.inertia * (1 + rng.uniform(-spread, spread))  # uniform scale keeps it physical
        phi[10 * k:10 * k + 10] = pin.Inertia(mass, com, ic).toDynamicParameters()
    phi[regressor.n_inertial:] *= 1 + rng.uniform(-0.3, 0.3, regressor.n_params - regressor.n_inertial)
    return phi


def recorded_log(robot, path, seconds: float = 4.0, dt: float = 1e-3, seed: int = 5, tamper=None):
    """A synthetic log written as a recorder writes it (:class:`sysid.dataset.DatasetWriter`, 0.1 s
    appended at a time: a chunk every 0.25 s of log time, 16 for 4 s); ``tamper(ds)`` returns the
    dataset written instead. Returns ``path``."""
    from sysid.dataset import DatasetWriter
    from sysid.regressor import Regressor

    ds = synthetic_dataset(robot, Regressor(robot).nominal(), seconds=seconds, dt=dt, seed=seed)
    if tamper is not None:
        ds = tamper(ds)
    step = max(1, int(round(0.1 / dt)))
    with DatasetWriter(path, ds.names, ds.metadata) as writer:
        for start in range(0, ds.n_samples, step):
            rows = slice(start, start + step)
            writer.append(ds.t[rows], ds.q[rows], ds.dq[rows], ds.current[rows], ds.tau[rows])
    return path
