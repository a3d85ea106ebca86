"""Held-out error of ``sysid fit --method ols|idim-iv|didim``: the numbers of the methods table.

    python -m tests.methods_table sim [--encoder-counts 256] [--current-noise 0.05]
    python -m tests.methods_table kinova        (SYSID_REAL_DIR=<folder holding kinova_gen3>)
    python -m tests.methods_table ur5

``sim``: ever6 recorded by the built-in simulator (its drives' PID, recorded in the metadata),
one excitation, training run seed 0 and held-out run seed 1 (same trajectory, independent noise)
plus a held-out run of another excitation (``--preset random``). Noise: coarse encoder (noisy
velocity and acceleration after differentiation) and current noise. For each method: the
held-out relative torque error, the truth's on the same processed samples (the floor), and the
model error ``‖Y(φ − φ_true)‖ / ‖Y φ_true‖`` on the held-out run's regressor (what the noise
does not hide).

``kinova``: the Kinova Gen3 logs (no recorded controller): IDIM-IV with the recorded positions
tracked by the built-in PID tuned at ``--bandwidth`` (a stiff loop: the instruments are
noise-free states near the measured ones); DIDIM is not run, its output error would measure the
assumed loop, not the robot.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

SYSID = str(Path(sys.executable).with_name("sysid"))


def _run(*args: str) -> None:
    subprocess.run([SYSID, *args], check=True, capture_output=True, text=True)


def _fit(robot, train, validate, method: str, gains: str | None = None, settings=None, iterations: int = 20):
    from sysid.estimation import FitSettings, identify
    from sysid.estimation.pipeline import expand_inputs
    from sysid.pipeline.refine import MethodOptions, refine_fit

    settings = settings or FitSettings()
    began = time.perf_counter()
    result, extra = identify(robot, train, validate, settings)
    result, extra = refine_fit(result, extra, expand_inputs(train), expand_inputs(validate), settings,
                               MethodOptions(method, gains, iterations), progress=True)
    return result, extra, time.perf_counter() - began


def _heldout(result, extra, path: str, phi_true: np.ndarray | None):
    """(relative error of the fit, of the truth, model error) on one held-out file."""
    from sysid.estimation import metrics_of
    from sysid.estimation.instruments import measured_normal_equations
    from sysid.pipeline.refine import MethodOptions, _runs
    from sysid.estimation import FitSettings

    info = next(i for i in extra["validation_inputs"] if i["path"] == path)
    run = _runs(result.regressor, [Path(path)], [info], FitSettings(), MethodOptions(), closed_loop=False)[0]
    ne = measured_normal_equations(result.regressor, run.measured)
    fit = metrics_of(ne, result.phi).relative_error
    if phi_true is None:
        return fit, None, None
    truth = metrics_of(ne, phi_true).relative_error
    a = ne.yty_raw.sum(axis=0)
    d = result.phi - phi_true
    model = float(np.sqrt(d @ a @ d / (phi_true @ a @ phi_true)))
    return fit, truth, model


def sim_table(encoder_counts: int, current_noise: float) -> list[dict]:
    from sysid.model import load_robot

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        _run("excite", "ever6", "-o", str(folder / "traj.csv"))
        _run("excite", "ever6", "--preset", "random", "-o", str(folder / "other.csv"))
        noise = ["--encoder-counts", str(encoder_counts), "--current-noise", str(current_noise)]
        _run("record", "ever6", str(folder / "traj.csv"), "-o", str(folder / "train.mcap"), *noise)
        _run("record", "ever6", str(folder / "traj.csv"), "-o", str(folder / "val.mcap"), "--seed", "1", *noise)
        _run("record", "ever6", str(folder / "other.csv"), "-o", str(folder / "other.mcap"), "--seed", "2", *noise)
        from sysid.dataset import read_dataset

        truth = read_dataset(folder / "train.mcap").metadata["truth"]["parameters"]
        robot = load_robot("ever6")
        held = [str(folder / "val.mcap"), str(folder / "other.mcap")]
        for method in ("ols", "idim-iv", "didim"):
            result, extra, seconds = _fit(robot, [folder / "train.mcap"], held, method)
            phi_true = np.array([truth["values"][truth["names"].index(n)] for n in result.regressor.names])
            for path in held:
                fit, floor, model = _heldout(result, extra, path, phi_true)
                rows.append({"method": method, "heldout": Path(path).name, "relative_error": fit,
                             "truth_relative_error": floor, "model_error": model, "seconds": seconds,
                             "converged": extra["method"].get("converged", True),
                             "iterations": extra["method"].get("iterations", 0)})
    return rows


def kinova_table(bandwidth: float, iterations: int) -> list[dict]:
    from tests.kinova import real_dir
    from tests.kinova_grid import setup

    if real_dir() is None:
        raise SystemExit("the Kinova logs are not on this machine (shared/real/kinova_gen3)")
    rows = []
    for channel in ("current", "sensor"):
        with tempfile.TemporaryDirectory() as tmp:
            robot, train, validate = setup(channel, Path(tmp))
            for method in ("ols", "idim-iv"):
                gains = None if method == "ols" else f"bandwidth={bandwidth:g}"
                result, extra, seconds = _fit(robot, train, validate, method, gains, iterations=iterations)
                errors = [m.relative_error for _, m in result.validation]
                rows.append({"channel": channel, "method": method, "relative_error": float(np.mean(errors)),
                             "seconds": seconds, "converged": extra["method"].get("converged", True),
                             "iterations": extra["method"].get("iterations", 0),
                             "reason": extra["method"].get("reason"), "loop": gains})
                print(json.dumps(rows[-1]), file=sys.stderr, flush=True)  # a long run: each row as it comes
    return rows


def ur5_table(bandwidth: float) -> list[dict]:
    """The MuJoCo cross-engine UR5 (tests/integration/test_mujoco_cross_engine.py): 100 Hz, 30 s training
    with 0.5 N·m torque noise, a noise-free 20 s held-out motion; an open-loop log (MuJoCo's inverse
    dynamics of a given motion), so IDIM-IV tracks the recorded positions with the built-in PID."""
    from sysid.estimation import metrics_of
    from sysid.estimation.instruments import measured_normal_equations
    from sysid.model import robot_from_urdf
    from sysid.pipeline.refine import MethodOptions as Options
    from sysid.pipeline.refine import _runs
    from sysid.estimation import FitSettings
    from sysid.regressor import FrictionModel, Regressor
    from tests.export.engines import ERD_ARMS, VENDOR_MOTORS, erd_robots
    from tests.integration import test_mujoco_cross_engine as cross
    from tests.helpers import smooth_motion
    from sysid.dataset import Dataset, write_dataset

    robot = robot_from_urdf(erd_robots() / ERD_ARMS["ur5"], VENDOR_MOTORS)
    regressor = Regressor(robot, FrictionModel.uniform(robot.joints, ("fv", "fc")))
    model = cross._mujoco_model(erd_robots() / ERD_ARMS["ur5"], robot.joints)
    truth = regressor.nominal().copy()
    for i, joint in enumerate(robot.joints):
        truth[regressor.names.index(f"{joint}.fv")] = cross.VISCOUS[i]
        truth[regressor.names.index(f"{joint}.fc")] = cross.COULOMB[i]
    rng = np.random.default_rng(7)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        def run(name: str, seconds: float, seed: int, noise: float) -> Path:
            t, q, dq, ddq = smooth_motion(robot, seconds, 0.01, seed)
            tau = cross._mujoco_torque(model, robot.joints, q, dq, ddq, regressor.friction.coulomb_eps)
            tau = tau + noise * rng.standard_normal(tau.shape)
            ds = Dataset(t=t, q=q, dq=dq, current=tau / robot.torque_per_amp(), tau=tau, names=robot.joints,
                         metadata={"robot": robot.name})
            return write_dataset(ds, Path(tmp) / f"{name}.mcap")

        train, held = run("train", 30.0, 1, cross.NOISE_NM), run("heldout", 20.0, 2, 0.0)
        for method in ("ols", "idim-iv"):
            gains = None if method == "ols" else f"bandwidth={bandwidth:g}"
            result, extra, seconds = _fit(robot, [train], [held], method, gains)
            info = extra["validation_inputs"][0]
            checked = _runs(result.regressor, [held], [info], FitSettings(), Options(), closed_loop=False)[0]
            ne = measured_normal_equations(result.regressor, checked.measured)
            rows.append({"robot": "ur5 (MuJoCo)", "method": method, "rmse": metrics_of(ne, result.phi).rmse_total,
                         "truth_rmse": metrics_of(ne, truth).rmse_total, "seconds": seconds,
                         "converged": extra["method"].get("converged", True),
                         "iterations": extra["method"].get("iterations", 0)})
    return rows


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("which", choices=("sim", "kinova", "ur5"))
    parser.add_argument("--encoder-counts", type=int, default=256)
    parser.add_argument("--current-noise", type=float, default=0.05)
    parser.add_argument("--bandwidth", type=float, default=10.0)
    parser.add_argument("--iterations", type=int, default=20, help="kinova: --method-iterations")
    args = parser.parse_args(argv)
    tables = {"sim": lambda: sim_table(args.encoder_counts, args.current_noise),
              "kinova": lambda: kinova_table(args.bandwidth, args.iterations), "ur5": lambda: ur5_table(args.bandwidth)}
    rows = tables[args.which]()
    for row in rows:
        print(json.dumps(row))


if __name__ == "__main__":
    main()
