"""The foreign-arms tier's fixture: one own-arm run per arm, shared by every test function.

``own_arm`` is the run of :func:`tests.foreign.own_arm.run_own_arm` in a scratch folder:
the UR5 at one period with its shoulder and elbow identified (wrists locked) in the default
suite (the cheapest run: ~10 s of CPU, most of it the report's figures), and the UR5, the
Panda and the xArm 7 with every arm joint at three periods, marked ``slow``. A test of the tier
takes ``own_arm`` and judges the steps it needs (``own_arm.steps["excite"].json`` is excite's
``--json`` summary, ``own_arm.path("train.mcap")`` the recording, ...); a test that needs one more
command runs it with :func:`tests.foreign.own_arm.sysid` on the run's files into its own
``tmp_path`` (as the mesh-clearance and unit-refusal checks will), leaving the shared folder as
the path wrote it.
"""

from __future__ import annotations

from dataclasses import replace

import pytest

from tests.foreign.own_arm import ARMS, OwnArmRun, run_own_arm

#: (arm, periods, optimiser iterations, identified joints or None for the arm's) per fixture parameter.
RUNS = {
    "ur5-short": ("ur5", 1, 10, ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint")),
    "ur5": ("ur5", 3, 30, None),
    "panda": ("panda", 3, 10, None),
    "xarm7": ("xarm7", 3, 10, None),
}


@pytest.fixture(scope="module", params=[pytest.param("ur5-short"),
                                        *(pytest.param(k, marks=pytest.mark.slow) for k in ("ur5", "panda", "xarm7"))])
def own_arm(request, tmp_path_factory) -> OwnArmRun:
    """The own-arm path of one arm, run once per module (see the module docstring)."""
    name, periods, max_iter, joints = RUNS[request.param]
    arm = ARMS[name] if joints is None else replace(ARMS[name], joints=joints)
    return run_own_arm(arm, tmp_path_factory.mktemp(request.param), periods=periods, max_iter=max_iter)
