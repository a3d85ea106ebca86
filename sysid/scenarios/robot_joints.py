"""Which joints and frames each paper scenario uses on a robot: the one place with literal joint names.

The paper's experiments name joints by number (joint 1 and 4 for the handshake, joints 2 and
4 of both arms for the hug); a robot maps them to its own joint and frame names here. Only ever6
(the paper's robot) has a mapping. A scenario reads its joints with :func:`scenario_joints`
from the spec's robot, never by name in its code.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

from sysid.errors import InputError

__all__ = ["SCENARIO_JOINTS", "ScenarioJoints", "scenario_joints"]


@dataclass(frozen=True)
class ScenarioJoints:
    """The joints a scenario moves, holds and locks on one robot.

    Attributes:
        admitted: (robot joint, paper joint) pairs the admittance moves, in order; the paper
            joint (``joint4``) keys the presets of :mod:`sysid.runtime.presets`.
        hold_deg: joints held at an angle [deg] (every other joint holds 0).
        locked_deg: joints locked out of the model at an angle [deg].
        contact_frames: frames a body can touch (the hug's).
        arm_frames: frames drawn as the arms in a figure (shoulder, elbow, wrist, hand of each side).
    """

    admitted: tuple[tuple[str, str], ...]
    hold_deg: Mapping[str, float] = field(default_factory=dict)
    locked_deg: Mapping[str, float] = field(default_factory=dict)
    contact_frames: tuple[str, ...] = ()
    arm_frames: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not self.admitted:
            raise InputError("a scenario's joint assignment needs at least one admitted joint")

    @property
    def names(self) -> list[str]:
        """The admitted robot joints, in order."""
        return [joint for joint, _ in self.admitted]


def _ever6() -> dict[str, ScenarioJoints]:
    from sysid.runtime.presets import TABLE5_INITIAL_DEG  # the hug's Table 5 posture

    return {
        "alpha": ScenarioJoints(admitted=(("r_joint4", "joint4"),), hold_deg={"r_joint1": 30.0, "r_joint2": 10.0}),
        "handshake": ScenarioJoints(admitted=(("r_joint1", "joint1"), ("r_joint4", "joint4")),
                                    hold_deg={"r_joint2": 10.0}),
        "hug": ScenarioJoints(
            admitted=(("l_joint2", "joint2"), ("l_joint4", "joint4"), ("r_joint2", "joint2"), ("r_joint4", "joint4")),
            hold_deg={"l_joint1": TABLE5_INITIAL_DEG["joint1"], "r_joint1": TABLE5_INITIAL_DEG["joint1"]},
            locked_deg={"l_joint3": TABLE5_INITIAL_DEG["joint3"], "r_joint3": TABLE5_INITIAL_DEG["joint3"]},
            contact_frames=("l_link5", "l_link6", "l_hand", "r_link5", "r_link6", "r_hand"),
            arm_frames=("l_link1", "l_link4", "l_link5", "l_hand", "r_link1", "r_link4", "r_link5", "r_hand")),
    }


#: robot → builder of its scenario → joints table (built on use: Table 5 lives in sysid.runtime).
SCENARIO_JOINTS: Mapping[str, Callable[[], dict[str, ScenarioJoints]]] = MappingProxyType({"ever6": _ever6})


def scenario_joints(robot: str, scenario: str) -> ScenarioJoints:
    """The joints ``scenario`` uses on ``robot``.

    Raises:
        InputError: the robot has no assignment for it.
    """
    table = SCENARIO_JOINTS[robot]() if robot in SCENARIO_JOINTS else {}
    if scenario not in table:
        runs_on = sorted(r for r, build in SCENARIO_JOINTS.items() if scenario in build())
        raise InputError(f"scenario {scenario} has no joint assignment for robot {robot!r}; it runs on {runs_on}")
    return table[scenario]
