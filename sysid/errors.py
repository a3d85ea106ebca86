"""The error hierarchy of sysid.

Every error the library raises on bad input is a :class:`SysidError`. Each subclass also
inherits the matching built-in exception, so ``except ValueError`` keeps working for callers
who do not know sysid. Messages are one line: what was expected, what came, and the fix.
The CLI turns any ``SysidError`` into that line on stderr and exit code 2.
"""

from __future__ import annotations

__all__ = [
    "SysidError",
    "InputError",
    "ModelError",
    "MotorSpecError",
    "UnknownRobotError",
    "JointMismatchError",
    "DatasetError",
    "LimitViolationError",
    "SolverError",
    "BenchError",
]


class SysidError(Exception):
    """Base of every error sysid raises on purpose."""


class InputError(SysidError, ValueError):
    """A value given by the user (flag, file field, array) is malformed or out of range."""


class ModelError(SysidError, ValueError):
    """A robot description (URDF, DH table) is missing, malformed or unusable."""


class MotorSpecError(SysidError, ValueError):
    """A motors YAML names unknown joints or holds non-physical values."""


class UnknownRobotError(SysidError, KeyError):
    """A bundled robot name that the registry does not hold."""

    def __str__(self) -> str:  # KeyError would print the message in quotes
        return str(self.args[0]) if self.args else ""


class JointMismatchError(SysidError, ValueError):
    """Joint names in data or parameters do not match the robot model."""


class DatasetError(SysidError, ValueError):
    """A dataset or log file is empty, truncated, non-finite or inconsistent."""


class LimitViolationError(SysidError, ValueError):
    """A trajectory or command exceeds the robot's position, velocity, acceleration or torque limits."""


class SolverError(SysidError, RuntimeError):
    """A numerical solver failed, reported infeasibility, or returned an unverified solution."""


class BenchError(SysidError, RuntimeError):
    """A benchmark step failed (its command exited with an error or ran out of time)."""
