"""Which joints and frames each paper scenario uses on a robot, from the robot's registry entry.

The paper's experiments name joints by number (joint 1 and 4 for the handshake, joints 2 and
4 of both arms for the hug). This module holds each scenario's recipe in that numbering; the
robot's registry entry (:class:`sysid.model.bundled.PaperArm`, ``scenario_arms``) says which
of its joints and frames play the paper's on which arm, so no robot's joint names appear
here. A scenario reads its joints with :func:`scenario_joints` from the spec's robot.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType

from sysid.errors import InputError
from sysid.model.bundled import PaperArm
from sysid.model.registry import scenario_arms

__all__ = ["RECIPES", "ScenarioJoints", "scenario_joints"]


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


def _alpha(arms: Sequence[PaperArm]) -> ScenarioJoints:
    (arm,) = arms  # §V-B: joint 4 of one arm, joints 1 and 2 held out of the way
    return ScenarioJoints(admitted=((arm.joint(4), "joint4"),), hold_deg={arm.joint(1): 30.0, arm.joint(2): 10.0})


def _handshake(arms: Sequence[PaperArm]) -> ScenarioJoints:
    (arm,) = arms  # Table 4: joints 1 and 4 of the shaking arm
    return ScenarioJoints(admitted=((arm.joint(1), "joint1"), (arm.joint(4), "joint4")), hold_deg={arm.joint(2): 10.0})


def _hug(arms: Sequence[PaperArm]) -> ScenarioJoints:
    from sysid.runtime.presets import TABLE5_INITIAL_DEG  # the hug's Table 5 posture

    return ScenarioJoints(  # Table 6: joints 2 and 4 of both arms; joint 1 held, joint 3 locked (Table 5)
        admitted=tuple((arm.joint(k), f"joint{k}") for arm in arms for k in (2, 4)),
        hold_deg={arm.joint(1): TABLE5_INITIAL_DEG["joint1"] for arm in arms},
        locked_deg={arm.joint(3): TABLE5_INITIAL_DEG["joint3"] for arm in arms},
        contact_frames=tuple(f for arm in arms for f in arm.contact_frames),
        arm_frames=tuple(f for arm in arms for f in arm.drawn_frames))


#: scenario → its recipe in the paper's joint numbering, applied to the arms the robot's entry lists.
RECIPES: Mapping[str, Callable[[Sequence[PaperArm]], ScenarioJoints]] = MappingProxyType(
    {"alpha": _alpha, "handshake": _handshake, "hug": _hug})


def scenario_joints(robot: str, scenario: str) -> ScenarioJoints:
    """The joints ``scenario`` uses on ``robot``.

    Raises:
        InputError: the scenario has no recipe, or the robot's registry entry lists no arms for it.
    """
    if scenario not in RECIPES:
        raise InputError(f"scenario {scenario} has no joint recipe; add one to sysid.scenarios.robot_joints.RECIPES")
    return RECIPES[scenario](scenario_arms(robot, scenario))
