"""Physics identity behind the payload fit: a rigid load adds its ten parameters to its link's."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from hypothesis import given, settings
from hypothesis import strategies as st

from sysid.model import load_robot
from sysid.model.payload import Payload
from sysid.regressor import Regressor

ROBOT = load_robot("vsa_torso")
REG = Regressor(ROBOT)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_load_torque_is_its_link_columns_times_its_parameters(seed):
    rng = np.random.default_rng(seed)
    link = ROBOT.link_names[rng.integers(ROBOT.dof)]
    a, b = rng.uniform(1e-4, 1e-2, 2)
    c = rng.uniform(abs(a - b) + 1e-6, a + b)  # triangle inequality: a real body
    q_rot = np.linalg.qr(rng.standard_normal((3, 3)))[0]
    load = Payload(link, float(rng.uniform(0.1, 3.0)), rng.uniform(-0.2, 0.2, 3), q_rot @ np.diag([a, b, c]) @ q_rot.T)
    q, dq, ddq = (rng.uniform(-1, 1, ROBOT.dof) for _ in range(3))
    loaded = ROBOT.model.copy()
    k = ROBOT.link_names.index(link) + 1
    loaded.inertias[k] = loaded.inertias[k] + pin.Inertia(load.mass, load.com, load.inertia)
    extra = (pin.rnea(loaded, loaded.createData(), q, dq, ddq)
             - pin.rnea(ROBOT.model, ROBOT.model.createData(), q, dq, ddq))
    y = REG.matrix(q, dq, ddq)[0][:, 10 * (k - 1):10 * k]
    # the same algebra two ways: rounding only (torques of order 10 N·m)
    np.testing.assert_allclose(y @ load.phi(), extra, atol=1e-9)
    np.testing.assert_allclose(Payload.from_phi(link, load.phi()).inertia, load.inertia, atol=1e-12)
