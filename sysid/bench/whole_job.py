"""``sysid bench --whole-job``: what a user waits for, from a CSV log to params.json.

The job: a 7-DOF arm of example-robot-data (the Panda, fingers locked), 30 s of
synthetic log at 100 Hz (:mod:`sysid.bench.data`: the nominal model's torque on a random
Fourier excitation, with noise) as a CSV file for training and another for validation.

* **sysid**: one process, ``sysid fit ROBOT train.csv --validate val.csv -o params.json``
  with the defaults: the CSV read, checked and resampled, the preprocessing, the fit, the
  validation, params.json (imports and start-up included);
* **OLS floor**: one process of the least a fit must do, written here (:data:`OLS_FLOOR`):
  import numpy and pinocchio, load the URDF, read both CSV files with ``numpy.loadtxt``,
  q̈ by ``numpy.gradient`` of the velocity (no filtering), the joint-torque regressor per
  sample (``pin.computeJointTorqueRegressor``) plus viscous and Coulomb columns, one
  ``numpy.linalg.lstsq``, the validation RMSE, a JSON file;
* **FIGAROH** (a peer, PyPI ``figaroh``, extra ``[peer]``): its identification path
  (:data:`FIGAROH_OLS`), measured when it is importable here or in the interpreter
  ``$SYSID_BENCH_FIGAROH_PYTHON`` names, else ``null``.

Both run as child processes with single-threaded BLAS, alternating, ``repeats`` times; the
report gives the medians and their ratio (target: sysid ≤ 2× the floor), plus the first
(cold: kernel compile on a new robot) sysid run.
"""

from __future__ import annotations

import importlib.util
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from sysid.bench.memory import compile_sysid
from sysid.errors import BenchError

__all__ = ["FIGAROH_OLS", "OLS_FLOOR", "figaroh_python", "WHOLE_JOB_SCHEMA", "WHOLE_JOB_TARGET", "panda_urdf", "run_whole_job", "write_job_inputs"]

WHOLE_JOB_SCHEMA = "sysid.bench.whole_job/1"
WHOLE_JOB_TARGET = 2.0
"""sysid's whole job over the OLS floor, at most."""
_ARM = tuple(f"panda_joint{k}" for k in range(1, 8))

OLS_FLOOR = r'''
import json, sys
import numpy as np
import pinocchio as pin

urdf, train, val, out, joints = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4], sys.argv[5].split(",")
full = pin.buildModelFromUrdf(urdf)
lock = [full.getJointId(n) for n in full.names[1:] if n not in joints]
model = pin.buildReducedModel(full, lock, pin.neutral(full)) if lock else full
data = model.createData()
n = model.nv

def load(path):
    with open(path) as f:
        header = f.readline().strip().split(",")
    values = np.loadtxt(path, delimiter=",", skiprows=1)
    col = {h: i for i, h in enumerate(header)}
    t = values[:, col["t"]]
    q = values[:, [col[f"{j}.q"] for j in joints]]
    dq = values[:, [col[f"{j}.dq"] for j in joints]]
    tau = values[:, [col[f"{j}.i"] for j in joints]]  # N*K = 1: the current is the torque
    ddq = np.gradient(dq, t, axis=0)
    rows = []
    for k in range(len(t)):
        y = pin.computeJointTorqueRegressor(model, data, q[k], dq[k], ddq[k])
        rows.append(np.hstack([y, np.diag(dq[k]), np.diag(np.sign(dq[k]))]))
    return np.vstack(rows), tau.reshape(-1)

a, b = load(train)
phi = np.linalg.lstsq(a, b, rcond=None)[0]
av, bv = load(val)
rmse = float(np.sqrt(np.mean((av @ phi - bv) ** 2)))
with open(out, "w") as f:
    json.dump({"parameters": phi.tolist(), "train_rmse": float(np.sqrt(np.mean((a @ phi - b) ** 2))),
               "validation_rmse": rmse}, f)
'''


FIGAROH_OLS = r'''
import json, sys, warnings
import numpy as np
import pandas as pd
import pinocchio as pin
from figaroh.identification.parameter import get_standard_parameters
from figaroh.tools.regressor import build_regressor_basic, build_regressor_reduced, get_index_eliminate
from figaroh.tools.qrdecomposition import double_QR

warnings.simplefilter("ignore", DeprecationWarning)
urdf, train, val, out, joints = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4], sys.argv[5].split(",")
full = pin.buildModelFromUrdf(urdf)
lock = [full.getJointId(n) for n in full.names[1:] if n not in joints]
model = pin.buildReducedModel(full, lock, pin.neutral(full))

class Robot:  # what FIGAROH's RegressorBuilder reads: .model and .data
    pass

robot = Robot()
robot.model, robot.data = model, model.createData()
config = {"has_friction": True, "is_joint_torques": True, "is_external_wrench": False,
          "act_idxv": list(range(model.nv))}
params_std = get_standard_parameters(model, config)  # inertial; the friction blocks follow, as in the regressor
params_std.update({f"{kind}_{name}": 0.0 for kind in ("fv", "fs") for name in model.names[1:]})

def load(path):
    frame = pd.read_csv(path)
    t = frame["t"].to_numpy()
    q = frame[[f"{j}.q" for j in joints]].to_numpy()
    dq = frame[[f"{j}.dq" for j in joints]].to_numpy()
    tau = frame[[f"{j}.i" for j in joints]].to_numpy()
    ddq = np.gradient(dq, t, axis=0)
    w = build_regressor_basic(robot, q, dq, ddq, config)
    return w, tau.T.reshape(-1)  # FIGAROH stacks the regressor joint by joint

w, tau = load(train)
idx_e, params_r = get_index_eliminate(w, params_std, 1e-6)
w_e = build_regressor_reduced(w, idx_e)
w_b, base, expr, phi_b = double_QR(tau, w_e, params_r)
phi_r = np.linalg.lstsq(w_e, tau, rcond=None)[0]  # a standard solution with the same fit, for validation
wv, tauv = load(val)
rmse = float(np.sqrt(np.mean((build_regressor_reduced(wv, idx_e) @ phi_r - tauv) ** 2)))
with open(out, "w") as f:
    json.dump({"n_base": len(phi_b), "train_rmse": float(np.sqrt(np.mean((w_b @ phi_b - tau) ** 2))),
               "validation_rmse": rmse}, f)
'''
"""The peer's script: FIGAROH's own regressor (``build_regressor_basic``), column elimination
and double QR for the base parameters, pandas for the CSV, as its identification examples do;
the validation error from the same eliminated regressor."""


def figaroh_python() -> str | None:
    """An interpreter with FIGAROH: this one when ``figaroh`` imports here, else
    ``$SYSID_BENCH_FIGAROH_PYTHON`` (a separate venv: FIGAROH pins its own dependencies), else None."""
    if importlib.util.find_spec("figaroh") is not None:
        return sys.executable
    other = os.environ.get("SYSID_BENCH_FIGAROH_PYTHON", "").strip()
    return other or None


def panda_urdf() -> Path:
    """The Panda URDF of example-robot-data.

    Raises:
        BenchError: example-robot-data is not installed (it is in the test extra).
    """
    import pinocchio

    roots = [Path(sys.prefix) / "share", Path(pinocchio.__file__).resolve().parents[4] / "share"]
    for root in roots:
        for base in (root / "example-robot-data", root.parent / "cmeel.prefix" / "share" / "example-robot-data"):
            path = base / "robots" / "panda_description" / "urdf" / "panda.urdf"
            if path.is_file():
                return path
    found = sorted(Path(sys.prefix).glob("lib/python*/site-packages/cmeel.prefix/share/example-robot-data/robots/"
                                         "panda_description/urdf/panda.urdf"))
    if found:
        return found[0]
    raise BenchError("--whole-job needs example-robot-data (the Panda URDF): pip install example-robot-data")


def write_job_inputs(folder: Path, seconds: float = 30.0, rate_hz: float = 100.0) -> dict[str, Path]:
    """The job's files in ``folder``: motors YAML (N·K = 1), train.csv and val.csv.

    Returns:
        ``{"urdf", "motors", "train", "val"}`` paths.
    """
    from sysid.bench.data import SyntheticLog, synthetic_dataset
    from sysid.model import load_robot

    urdf = panda_urdf()
    motors = folder / "panda_motors.yaml"
    motors.write_text("# bench: N*K = 1, so the logged current is the joint torque [N*m]\njoints:\n" +
                      "".join(f"  {j}: {{gear_ratio: 1, torque_constant: 1.0}}\n" for j in _ARM), encoding="utf-8")
    robot = load_robot(urdf, motors=motors, joints=list(_ARM))
    out = {"urdf": urdf, "motors": motors}
    header = ",".join(["t"] + [f"{j}.{k}" for k in ("q", "dq", "i") for j in robot.joints])
    for name, seed in (("train", 0), ("val", 1)):
        ds = synthetic_dataset(robot, SyntheticLog(seconds, rate_hz, seed=seed, current_noise=0.05))
        path = folder / f"{name}.csv"
        np.savetxt(path, np.column_stack([ds.t, ds.q, ds.dq, ds.current]), delimiter=",", header=header,
                   comments="", fmt="%.17g")
        out[name] = path
    return out


def _child(cmd: list[str], what: str) -> float:
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    start = time.perf_counter()
    run = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    seconds = time.perf_counter() - start
    if run.returncode != 0:
        tail = " ".join(run.stderr.strip().splitlines()[-1:])[:300]
        raise BenchError(f"whole job: {what} failed (exit {run.returncode}): {tail}")
    return seconds


_WATCHED = ("scipy", "scipy.signal", "scipy.interpolate", "casadi", "pinocchio", "numpy", "sysid_cli", "sysid.estimation",
            "sysid.acquisition.importer", "mcap", "yaml")


def _import_breakdown(cmd: list[str]) -> dict[str, float]:
    """Cumulative import time [s] of the watched top-level modules in one run of ``cmd``
    (``-X importtime``; a module counted where it is first imported), and their total."""
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    run = subprocess.run([cmd[0], "-X", "importtime", *cmd[1:]], capture_output=True, text=True, env=env, timeout=600)
    out: dict[str, float] = {}
    total = 0.0
    for line in run.stderr.splitlines():
        if not line.startswith("import time:"):
            continue
        parts = line.split("|")
        try:
            cumulative = int(parts[1]) * 1e-6
        except ValueError:
            continue
        raw = parts[2]
        name = raw.strip()
        if raw.startswith(" ") and not raw.startswith("  "):  # depth 0: imported by the script itself
            total += cumulative
        if name in _WATCHED and name not in out:
            out[name] = cumulative
    out["all_imports"] = total
    return out


def run_whole_job(repeats: int = 3, workdir: str | Path | None = None, seconds: float = 30.0,
                  progress: Callable[[str], None] | None = None) -> dict:
    """Measure the whole job against the OLS floor (and FIGAROH when installed).

    Args:
        repeats: alternating runs of each (>= 1); medians are reported.
        workdir: folder for the inputs and outputs (a temporary one when None).
        seconds: log length [s] of each CSV (30 s in the documented job).
        progress: called with a short label before each run.

    Returns:
        The JSON report (schema :data:`WHOLE_JOB_SCHEMA`).
    """
    if repeats < 1:
        raise BenchError(f"--repeats must be >= 1, got {repeats}")
    say = progress or (lambda label: None)
    say("byte-compiling sysid (as pip does at install)")
    compiled = compile_sysid()
    with tempfile.TemporaryDirectory(prefix="sysid-whole-job-") as tmp:
        folder = Path(workdir) if workdir is not None else Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        files = write_job_inputs(folder, seconds)
        script = folder / "ols_floor.py"
        script.write_text(OLS_FLOOR, encoding="utf-8")
        sysid_cmd = [sys.executable, "-m", "sysid_cli.app", "fit", str(files["urdf"]), str(files["train"]),
                     "--validate", str(files["val"]), "--motors", str(files["motors"]), "--joints", ",".join(_ARM),
                     "-o", str(folder / "params.json"), "--json"]
        floor_cmd = [sys.executable, str(script), str(files["urdf"]), str(files["train"]), str(files["val"]),
                     str(folder / "ols.json"), ",".join(_ARM)]
        peer = figaroh_python()
        runs = {"sysid": (sysid_cmd, "sysid fit"), "ols_floor": (floor_cmd, "the OLS floor script")}
        if peer is not None:
            (folder / "figaroh_ols.py").write_text(FIGAROH_OLS, encoding="utf-8")
            runs["figaroh"] = ([peer, str(folder / "figaroh_ols.py"), *floor_cmd[2:4], str(files["val"]),
                                str(folder / "figaroh.json"), ",".join(_ARM)], "FIGAROH's script")
        times: dict[str, list[float]] = {name: [] for name in runs}
        for k in range(repeats):
            for name, (cmd, what) in runs.items():  # alternating, so all see the same load
                say(f"{what} ({k + 1}/{repeats})")
                times[name].append(_child(cmd, what))
        say("sysid fit once more under -X importtime (where the time goes)")
        imports = _import_breakdown(sysid_cmd)
        params = json.loads((folder / "params.json").read_text())
        ols = json.loads((folder / "ols.json").read_text())
        peer_out = json.loads((folder / "figaroh.json").read_text()) if peer is not None else None
    median = {k: statistics.median(v) for k, v in times.items()}
    ratio = median["sysid"] / median["ols_floor"]
    validation = params.get("fit", {}).get("validation") or [{}]
    return {
        "schema": WHOLE_JOB_SCHEMA,
        "job": {"robot": "example-robot-data panda (7 arm joints, fingers locked)", "log_s": seconds,
                "rate_hz": 100.0, "files": "train.csv + val.csv (t, {joint}.q, .dq, .i; N*K = 1)",
                "blas_threads": 1, "repeats": repeats, "sysid_bytecode_compiled": compiled},
        "sysid_seconds": median["sysid"],
        "sysid_cold_seconds": times["sysid"][0],
        "ols_floor_seconds": median["ols_floor"],
        "whole_job_ratio_vs_ols": ratio,
        "target_ratio_vs_ols": WHOLE_JOB_TARGET,
        "target_met": ratio <= WHOLE_JOB_TARGET,
        "figaroh_seconds": median.get("figaroh"),
        "whole_job_ratio_vs_figaroh": median["sysid"] / median["figaroh"] if "figaroh" in median else None,
        "target_ratio_vs_figaroh": 0.5,
        "figaroh": (f"measured with {peer}" if peer is not None else
                    "not installed (optional extra [peer]: pip install figaroh, or SYSID_BENCH_FIGAROH_PYTHON)"),
        "times": times,
        "sysid_import_breakdown_s": imports,
        "accuracy": {"sysid_validation_rmse": validation[0].get("rmse_total"),
                     "ols_validation_rmse": ols["validation_rmse"],
                     "figaroh_validation_rmse": peer_out["validation_rmse"] if peer_out else None,
                     "figaroh_n_base": peer_out["n_base"] if peer_out else None},
        "floor": "one process: numpy + pinocchio imports, URDF, numpy.loadtxt of both CSVs, np.gradient for ddq, "
                 "computeJointTorqueRegressor per sample + viscous/Coulomb columns, numpy.linalg.lstsq, JSON",
    }
