"""External joint torques injected into a simulation (to validate an observer).

Sign (DESIGN.md): τ_ext is the torque the environment applies to the joint, positive along
the joint axis: ``M q̈ + C q̇ + G + τ_f = τ_motor + τ_ext``. A positive τ_ext pushes the joint
towards +q.

Sources, summed when several are given (``--tau-ext`` is repeatable):

* ``step:JOINT:AMPLITUDE:T0`` — AMPLITUDE [N·m] on JOINT for ``t >= T0`` [s];
* ``pulse:JOINT:AMPLITUDE:T0:WIDTH`` — AMPLITUDE for ``T0 <= t < T0 + WIDTH`` [s];
* a CSV file with a header ``t,<joint>,<joint>,...`` (any subset of the joints, [N·m]),
  interpolated linearly between rows and zero outside the file's time span.

Times are run times (0 at the first sample of the recording), compared at 1 ns resolution
(so a pulse from 0.2 s of width 0.1 s ends at the tick of 0.3 s). The simulation holds the
torque of each driver tick constant over the tick (zero-order hold).
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sysid.errors import FileFormatError, InputError, JointMismatchError
from sysid.paths import check_input

__all__ = ["TorqueEvent", "TorqueTable", "ExternalTorque", "parse_tau_ext", "read_tau_ext_csv"]


@dataclass(frozen=True)
class TorqueEvent:
    """A rectangular torque on one joint.

    Attributes:
        joint: joint name.
        amplitude: torque [N·m] (any sign, finite).
        t0: start time [s], >= 0.
        width: duration [s], > 0; inf for a step.
    """

    joint: str
    amplitude: float
    t0: float
    width: float = math.inf

    def __post_init__(self) -> None:
        if not (math.isfinite(self.amplitude) and math.isfinite(self.t0) and self.t0 >= 0.0 and self.width > 0.0):
            raise InputError(
                f"external torque on {self.joint}: expected finite amplitude, T0 >= 0 s and WIDTH > 0 s, got "
                f"{self.amplitude!r}, {self.t0!r}, {self.width!r}"
            )

    def describe(self) -> dict:
        """JSON-friendly description."""
        kind = "step" if math.isinf(self.width) else "pulse"
        out = {"kind": kind, "joint": self.joint, "amplitude_Nm": self.amplitude, "t0_s": self.t0}
        if kind == "pulse":
            out["width_s"] = self.width
        return out


@dataclass(frozen=True, eq=False)
class TorqueTable:
    """Tabulated torques on some joints.

    Attributes:
        t: (M,) times [s], strictly increasing.
        values: (M, k) torques [N·m], column j on ``joints[j]``.
        joints: k joint names.
        source: file it came from.
    """

    t: np.ndarray
    values: np.ndarray
    joints: tuple[str, ...]
    source: str = ""

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float)
        v = np.asarray(self.values, dtype=float)
        if t.ndim != 1 or t.size < 1 or v.shape != (t.size, len(self.joints)):
            raise FileFormatError(f"{self.source}: expected t (M,) and one column per joint, got {t.shape}, {v.shape}")
        if not (np.isfinite(t).all() and np.isfinite(v).all()) or (np.diff(t) <= 0.0).any():
            raise FileFormatError(f"{self.source}: expected finite values and strictly increasing t; repair the file")


@dataclass(frozen=True)
class ExternalTorque:
    """The external torque of a run: events and tables on named joints.

    Attributes:
        joints: the robot's joints, the column order of :meth:`sample`.
        events: steps and pulses.
        tables: tabulated torques.

    Raises:
        JointMismatchError: an event or table names a joint not in ``joints``.
    """

    joints: tuple[str, ...]
    events: tuple[TorqueEvent, ...] = ()
    tables: tuple[TorqueTable, ...] = ()

    def __post_init__(self) -> None:
        named = [e.joint for e in self.events] + [j for tab in self.tables for j in tab.joints]
        unknown = sorted(set(named) - set(self.joints))
        if unknown:
            raise JointMismatchError(
                f"--tau-ext names joint(s) {unknown}, not moved in this run; use one of {list(self.joints)}"
            )

    @property
    def is_zero(self) -> bool:
        """True when nothing is injected."""
        return not self.events and not self.tables

    def sample(self, t: np.ndarray) -> np.ndarray:
        """The torque at given times.

        Args:
            t: (M,) run times [s].

        Returns:
            (M, n) external torque [N·m], columns in ``joints`` order.
        """
        t = np.asarray(t, dtype=float)
        out = np.zeros((t.size, len(self.joints)))
        tol = 1e-9  # s: tick times k/rate and T0 + WIDTH in decimal meet at the nanosecond grid
        for ev in self.events:
            on = (t >= ev.t0 - tol) & (t < ev.t0 + ev.width - tol)
            out[on, self.joints.index(ev.joint)] += ev.amplitude
        for tab in self.tables:
            for j, name in enumerate(tab.joints):
                out[:, self.joints.index(name)] += np.interp(t, tab.t, tab.values[:, j], left=0.0, right=0.0)
        return out

    def describe(self) -> list[dict]:
        """JSON-friendly list of the sources."""
        return [e.describe() for e in self.events] + [
            {"kind": "file", "path": tab.source, "joints": list(tab.joints),
             "t_span_s": [float(tab.t[0]), float(tab.t[-1])]}
            for tab in self.tables
        ]


def read_tau_ext_csv(path: str | os.PathLike[str]) -> TorqueTable:
    """Read an external-torque CSV: header ``t,<joint>,...``, rows in SI (s, N·m).

    Raises:
        FileFormatError: missing file, no ``t`` column, non-numeric or non-finite values, fewer
            than one row, times not increasing.
    """
    path = Path(path)
    try:
        if path.exists():  # a regular file: a FIFO or device is one line, not a read that never ends
            check_input(path, what="--tau-ext")
        lines = [ln for ln in path.read_text(encoding="utf-8").splitlines() if ln.strip() and not ln.startswith("#")]
    except FileNotFoundError:
        raise FileFormatError(f"--tau-ext {path}: file not found; give a CSV t,<joint>,... or step:/pulse: spec") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise FileFormatError(f"--tau-ext {path}: cannot read it ({exc}); give a readable UTF-8 CSV") from None
    header = [h.strip() for h in lines[0].split(",")] if lines else []
    if not header or header[0] != "t" or len(header) < 2 or len(lines) < 2:
        raise FileFormatError(f"--tau-ext {path}: expected a header 't,<joint>,...' and at least one row of [s, N·m]")
    try:
        data = np.array([[float(x) for x in ln.split(",")] for ln in lines[1:]], dtype=float)
    except ValueError:
        raise FileFormatError(f"--tau-ext {path}: non-numeric value; expected numbers in s and N·m") from None
    if data.ndim != 2 or data.shape[1] != len(header):
        raise FileFormatError(f"--tau-ext {path}: rows must have {len(header)} fields like the header")
    return TorqueTable(data[:, 0], data[:, 1:], tuple(header[1:]), source=str(path))


def _number(text: str, what: str, item: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise InputError(f"--tau-ext {item!r}: {what} {text!r} is not a number") from None
    if not math.isfinite(value):
        raise InputError(f"--tau-ext {item!r}: {what} must be finite")
    return value


def parse_tau_ext(items: Iterable[str] | None, joints: Sequence[str]) -> ExternalTorque:
    """Build the external torque from ``--tau-ext`` values.

    Args:
        items: each ``step:JOINT:AMPLITUDE:T0``, ``pulse:JOINT:AMPLITUDE:T0:WIDTH`` or a CSV path.
        joints: the robot's identified joints.

    Raises:
        InputError: a malformed spec or file.
        JointMismatchError: a spec or file names an unknown joint.
    """
    events: list[TorqueEvent] = []
    tables: list[TorqueTable] = []
    for item in items or ():
        kind, _, rest = item.partition(":")
        if kind in ("step", "pulse"):
            parts = rest.split(":")
            want = 3 if kind == "step" else 4
            if len(parts) != want:
                form = "step:JOINT:AMPLITUDE:T0" if kind == "step" else "pulse:JOINT:AMPLITUDE:T0:WIDTH"
                example = f"{kind}:{joints[0]}:2.0:1.5" + (":0.5" if kind == "pulse" else "")
                raise InputError(f"--tau-ext {item!r}: expected {form} (N·m, s), e.g. {example}")
            amp = _number(parts[1], "AMPLITUDE", item)
            t0 = _number(parts[2], "T0", item)
            width = _number(parts[3], "WIDTH", item) if kind == "pulse" else math.inf
            events.append(TorqueEvent(parts[0], amp, t0, width))
        else:
            tables.append(read_tau_ext_csv(item))
    return ExternalTorque(tuple(joints), tuple(events), tuple(tables))
