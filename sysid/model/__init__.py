"""Robot models: URDF or DH chains through pinocchio, motors, limits, identified joints."""

from __future__ import annotations

from sysid.model.bundled import BUNDLED, BundledRobot, bundled_names, get_bundled, robot_dir, vsa_torso_urdf
from sysid.model.dh import DHLink, DHRow, dh_chain_fk, dh_chain_urdf, dh_transform
from sysid.model.drives import FrictionSpec, JointLimits, MotorSpec
from sysid.model.motors_yaml import JointDrive, load_motors, parse_motors
from sysid.model.registry import load_robot, parse_joint_list, parse_locks
from sysid.model.robot import RobotSpec, robot_from_urdf
from sysid.model.urdf import UrdfJoint, parse_urdf, read_urdf_text

__all__ = [
    "BUNDLED", "BundledRobot", "DHLink", "DHRow", "FrictionSpec", "JointDrive", "JointLimits",
    "MotorSpec", "RobotSpec", "UrdfJoint", "bundled_names", "dh_chain_fk", "dh_chain_urdf",
    "dh_transform", "get_bundled", "load_motors", "load_robot", "parse_joint_list", "parse_locks",
    "parse_motors", "parse_urdf", "read_urdf_text", "robot_dir", "robot_from_urdf", "vsa_torso_urdf",
]
