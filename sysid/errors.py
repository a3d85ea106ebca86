"""The error hierarchy of sysid.

Every error the library raises on bad input is a :class:`SysidError`. Each subclass also
inherits the matching built-in exception, so ``except ValueError`` keeps working for callers
who do not know sysid. Messages are one line: what was expected, what came, and the fix.
The CLI turns any ``SysidError`` into that line on stderr and exit code 2.

What the user gave is an :class:`InputError`; its subclasses say what kind of input failed::

    SysidError
    ├── InputError (ValueError)          a flag, setting or array is malformed or out of range
    │   ├── FileFormatError              an input file is missing, unreadable or not in its format
    │   ├── UnitError                    a unit is unknown, or missing where the data need one
    │   ├── JointMismatchError           joint names (data, parameters, --map, --friction) do not match
    │   ├── LimitViolationError          a trajectory, pose or command exceeds the robot's limits
    │   ├── OutputPathError              an output path cannot be written (or is an input)
    │   └── UnreachableTargetError       a Cartesian target the arm cannot reach
    ├── ModelError (ValueError)          a robot description is malformed or unusable
    ├── MotorSpecError (ValueError)      a motors YAML names unknown joints or is non-physical
    ├── UnknownRobotError (KeyError)     a bundled robot name the registry does not hold
    ├── DatasetError (ValueError)        a dataset or log is empty, truncated, non-finite, inconsistent
    ├── SolverError (RuntimeError)       a solver failed or returned an unverified solution
    └── BenchError (RuntimeError)        a benchmark step failed

:class:`DatasetWarning` (a ``UserWarning``) says a file was read only in part.
"""

from __future__ import annotations

import re

__all__ = [
    "SysidError",
    "InputError",
    "FileFormatError",
    "UnitError",
    "JointMismatchError",
    "LimitViolationError",
    "OutputPathError",
    "UnreachableTargetError",
    "ModelError",
    "MotorSpecError",
    "UnknownRobotError",
    "DatasetError",
    "SolverError",
    "BenchError",
    "DatasetWarning",
]


class SysidError(Exception):
    """Base of every error sysid raises on purpose.

    Its text shortens any number of more than ``MAX_DIGITS`` digits the user gave (a
    300-digit ``--starts``): the message says what came, not all of it (:meth:`shorten`).
    """

    #: Runs of more digits than this are shortened in messages.
    MAX_DIGITS = 20

    def __str__(self) -> str:
        return self.shorten(super().__str__())

    @staticmethod
    def shorten(text: str) -> str:
        """``text`` with each run of more than ``MAX_DIGITS`` digits cut to its first 12 and its length."""
        return re.sub(r"\d{%d,}" % (SysidError.MAX_DIGITS + 1),
                      lambda m: f"{m.group()[:12]}...({len(m.group())} digits)", text)


class InputError(SysidError, ValueError):
    """A value given by the user (flag, file field, array) is malformed or out of range."""


class FileFormatError(InputError):
    """An input file (trajectory or torque CSV, column map, bounds, collision or environment YAML,
    an MJCF to merge into, a URDF path) is missing, unreadable, or lacks the structure, column or
    key its format needs."""


class UnitError(InputError):
    """A unit flag names an unknown unit (``--time-unit``, ``--angle-unit``, ``--current-unit``,
    ``--effort-unit``) or the data need one that was not given."""


class JointMismatchError(InputError):
    """Joint names in data, parameters, a joint map or an option do not match the robot model
    (missing, unknown, or mapped twice)."""


class LimitViolationError(InputError):
    """A trajectory, pose or command exceeds the robot's position, velocity, acceleration or torque limits."""


class OutputPathError(InputError):
    """An output path that cannot be written: a directory, a missing parent folder, no write access,
    the wrong suffix, or one of the command's inputs."""


class UnreachableTargetError(InputError):
    """A Cartesian target the arm cannot reach within its joint limits."""


class ModelError(SysidError, ValueError):
    """A robot description (URDF, DH table) is missing, malformed or unusable."""


class MotorSpecError(SysidError, ValueError):
    """A motors YAML names unknown joints or holds non-physical values."""


class UnknownRobotError(SysidError, KeyError):
    """A bundled robot name that the registry does not hold."""

    def __str__(self) -> str:  # KeyError would print the message in quotes
        return str(self.args[0]) if self.args else ""


class DatasetError(SysidError, ValueError):
    """A dataset or log file is empty, truncated, non-finite or inconsistent."""


class SolverError(SysidError, RuntimeError):
    """A numerical solver failed, reported infeasibility, or returned an unverified solution."""


class BenchError(SysidError, RuntimeError):
    """A benchmark step failed (its command exited with an error or ran out of time)."""


class DatasetWarning(UserWarning):
    """A dataset file was read only in part (truncated, or samples missing on some topic)."""
