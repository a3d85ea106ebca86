"""Shared by the export tests: fits on short synthetic logs, and loading exports in engines that are not sysid."""

from __future__ import annotations

import importlib.metadata
from pathlib import Path

import numpy as np

from sysid.dataset import write_dataset
from sysid.estimation import FitOptions, FitSettings, identify
from sysid.estimation import identified_model
from sysid.regressor.identified import IdentifiedModel
from sysid.regressor import FrictionModel, Regressor, coulomb_shape

from tests.helpers import consistent_truth, synthetic_dataset

#: Motors given to vendor URDFs (which have none): every joint 100:1, so armature and ctrlrange are exercised.
VENDOR_MOTORS = {"defaults": {"gear_ratio": 100, "torque_constant": 0.05, "rotor_inertia": 1e-5, "current_limit": 8.0}}


def erd_robots() -> Path:
    """The robots folder of the installed example-robot-data."""
    dist = importlib.metadata.distribution("example-robot-data")
    return Path(dist.locate_file("cmeel.prefix/share/example-robot-data/robots"))


#: Fixed-base arms of example-robot-data (URDF path under robots/).
ERD_ARMS = {
    "panda": "panda_description/urdf/panda.urdf",
    "ur3": "ur_description/urdf/ur3_robot.urdf",
    "ur5": "ur_description/urdf/ur5_robot.urdf",
    "ur10": "ur_description/urdf/ur10_robot.urdf",
    "ur5_gripper": "ur_description/urdf/ur5_gripper.urdf",
    "kinova": "kinova_description/robots/kinova.urdf",
    "xarm7": "xarm_description/urdf/xarm7.urdf",
    "z1": "z1_description/urdf/z1.urdf",
    "so100": "so_arm_description/urdf/so100.urdf",
    "so101": "so_arm_description/urdf/so101.urdf",
    "talos_left_arm": "talos_data/robots/talos_left_arm.urdf",
    "baxter": "baxter_description/urdf/baxter.urdf",
    "double_pendulum": "double_pendulum_description/urdf/double_pendulum.urdf",
}


def fit_params(robot, folder: Path, consistency: str, seconds: float = 12.0, seed: int = 5,
               terms=("fv", "fc"), noise: float = 0.05) -> tuple[Path, object]:
    """Fit ``robot`` on a short synthetic log (white torque noise [N·m]) of a consistent truth; the
    params.json and the fit."""
    reg = Regressor(robot, FrictionModel.uniform(robot.joints, terms))
    truth = consistent_truth(reg, seed=seed)
    run = folder / "run.mcap"
    write_dataset(synthetic_dataset(robot, truth, seconds=seconds, seed=seed + 1, friction=reg.friction, noise=noise), run)
    result, extra = identify(robot, [run], [], FitSettings(options=FitOptions(consistency=consistency),
                                                             friction=terms))
    return identified_model(result, extra).save(folder / "params.json"), result


def mujoco_inverse(mjcf: Path, joints, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
    """(N, n) MuJoCo's inverse dynamics (mj_inverse, armature and damping in) of the exported MJCF,
    frictionloss, limits and contacts off (frictionloss is a constraint, not sysid's tanh law)."""
    import mujoco

    model = mujoco.MjModel.from_xml_path(str(mjcf))
    model.opt.disableflags |= (mujoco.mjtDisableBit.mjDSBL_FRICTIONLOSS | mujoco.mjtDisableBit.mjDSBL_LIMIT
                               | mujoco.mjtDisableBit.mjDSBL_CONTACT)
    data = mujoco.MjData(model)
    adr = [model.jnt_dofadr[model.joint(j).id] for j in joints]
    qadr = [model.jnt_qposadr[model.joint(j).id] for j in joints]
    out = np.empty_like(q)
    for k in range(len(q)):
        data.qpos[qadr] = q[k]
        data.qvel[adr] = dq[k]
        data.qacc[adr] = ddq[k]
        mujoco.mj_inverse(model, data)
        out[k] = data.qfrc_inverse[adr]
    return out


def friction_not_in_mujoco(params_path: Path, dq: np.ndarray) -> np.ndarray:
    """(N, n) the Coulomb (tanh) and offset torque sysid predicts, added to MuJoCo's inverse dynamics."""
    fr = IdentifiedModel.load(params_path).friction_arrays()
    return fr["fc"] * coulomb_shape(dq, fr["eps"][0]) + fr["fo"]
