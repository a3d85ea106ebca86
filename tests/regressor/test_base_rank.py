"""Base-parameter counts of real arms (example-robot-data) against an independent computation.

The independent count: pinocchio's own joint-torque regressor of the same URDF (joints not
identified locked at zero with ``buildReducedModel``), stacked over random states, and numpy's
SVD rank with its default tolerance (largest singular value × size × machine epsilon) on the
UNSCALED matrix. sysid's count comes from pivoted QR on its own regressor.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")
import sysconfig  # noqa: E402

#: example-robot-data installs its URDFs under cmeel.prefix of site-packages.
_ROOT = Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix" / "share" / "example-robot-data" / "robots"

from sysid.model.registry import load_robot  # noqa: E402
from sysid.regressor.base import base_parameters  # noqa: E402
from sysid.regressor.friction import FrictionModel  # noqa: E402
from sysid.regressor.regressor import Regressor  # noqa: E402

#: Fixed-base arms of example-robot-data that sysid loads (URDF with finite joint limits), with
#: the joints identified (None: all movable joints).
ARMS = {
    "panda_description/urdf/panda.urdf": tuple(f"panda_joint{k}" for k in range(1, 8)),
    "ur_description/urdf/ur3_robot.urdf": None,
    "ur_description/urdf/ur5_robot.urdf": None,
    "ur_description/urdf/ur10_robot.urdf": None,
    "xarm_description/urdf/xarm7.urdf": None,
    "z1_description/urdf/z1.urdf": None,
    "so_arm_description/urdf/so100.urdf": None,
    "so_arm_description/urdf/so101.urdf": None,
    "talos_data/robots/talos_left_arm.urdf": None,
}


def _urdf(rel: str) -> Path:
    path = _ROOT / rel
    if not path.is_file():
        pytest.skip(f"example-robot-data does not ship {rel} here ({_ROOT})")
    return path


def independent_rank(path: Path, joints: tuple[str, ...], n_states: int = 300) -> int:
    """Rank of pinocchio's torque regressor of the URDF (other joints locked at zero)."""
    model = pin.buildModelFromUrdf(str(path))
    lock = [model.getJointId(name) for name in model.names[1:] if name not in joints]
    if lock:
        model = pin.buildReducedModel(model, lock, pin.neutral(model))
    data = model.createData()
    rng = np.random.default_rng(7)
    lo = np.where(np.isfinite(model.lowerPositionLimit), model.lowerPositionLimit, -np.pi)
    hi = np.where(np.isfinite(model.upperPositionLimit), model.upperPositionLimit, np.pi)
    rows = [pin.computeJointTorqueRegressor(model, data, rng.uniform(lo, hi), rng.standard_normal(model.nv),
                                            rng.standard_normal(model.nv)).copy() for _ in range(n_states)]
    return int(np.linalg.matrix_rank(np.vstack(rows)))


def _sysid_rank(path: Path, joints):
    robot = load_robot(path, joints=list(joints) if joints else [])
    base = base_parameters(Regressor(robot, FrictionModel.uniform(robot.joints, ())))
    return base.rank, robot.joints, base


def test_panda_round_off_column_is_not_a_base_parameter():
    """Regression (issue 12): Panda's link2.mz column is round-off (~1e-15) on the unscaled
    regressor; equilibrated to unit length it used to pass for a 44th base parameter."""
    path = _urdf("panda_description/urdf/panda.urdf")
    rank, joints, base = _sysid_rank(path, ARMS["panda_description/urdf/panda.urdf"])
    assert rank == independent_rank(path, joints) == 43
    assert "panda_link2.mz" not in base.names


@pytest.mark.slow
@pytest.mark.parametrize("rel", sorted(ARMS))
def test_every_arm_matches_an_independent_count(rel):
    path = _urdf(rel)
    rank, joints, _ = _sysid_rank(path, ARMS[rel])
    assert rank == independent_rank(path, joints)
