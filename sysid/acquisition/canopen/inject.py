"""Faults injected into a rehearsal: ``--inject fault:JOINT@T``, ``heartbeat-loss:JOINT@T``, ``drop-sync:N[@T]``.

``fault`` and ``heartbeat-loss`` happen in an emulated drive (:mod:`.emulator`); ``drop-sync`` in the
master, which sends no SYNC (and no targets) for N periods, as a master that stalls would. T is
trajectory time [s] (0 at the first knot); a drop-sync without T falls in the middle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sysid.errors import InputError

__all__ = ["Injection", "parse_injections"]


@dataclass(frozen=True)
class Injection:
    """A fault injected into a rehearsal.

    Attributes:
        kind: ``fault``, ``heartbeat-loss`` (at a drive) or ``drop-sync`` (at the master).
        time: trajectory time [s] (0 at the first knot) where it happens.
        joint: the drive's joint (``fault``, ``heartbeat-loss``), "" for ``drop-sync``.
        count: SYNC periods dropped (``drop-sync``), else 0.
    """

    kind: str
    time: float
    joint: str = ""
    count: int = 0

    def __post_init__(self) -> None:
        if self.kind not in ("fault", "heartbeat-loss", "drop-sync"):
            raise InputError(f"--inject {self.kind}: expected fault:JOINT@T, heartbeat-loss:JOINT@T or drop-sync:N[@T]")
        if not (math.isfinite(self.time) and self.time >= 0):
            raise InputError(f"--inject {self.kind}: expected a time T >= 0 s, got {self.time!r}")
        if self.kind == "drop-sync" and self.count < 1:
            raise InputError(f"--inject drop-sync:{self.count}: expected N >= 1 SYNC periods")


def parse_injections(texts: list[str] | tuple[str, ...] | None, joints: tuple[str, ...],
                     duration: float) -> tuple[Injection, ...]:
    """``--inject`` values: ``fault:JOINT@T``, ``heartbeat-loss:JOINT@T``, ``drop-sync:N[@T]`` (T [s] of
    trajectory time; drop-sync defaults to the trajectory's middle).

    Raises:
        InputError: a malformed value or an unknown joint.
    """
    out = []
    for text in texts or ():
        kind, _, rest = text.partition(":")
        what, _, when = rest.partition("@")
        try:
            t = float(when) if when else (0.5 * duration if kind == "drop-sync" else math.nan)
        except ValueError:
            t = math.nan
        if kind == "drop-sync":
            try:
                count = int(what)
            except ValueError:
                raise InputError(f"--inject {text}: expected drop-sync:N[@T] with N periods, e.g. drop-sync:5"
                                 ) from None
            out.append(Injection(kind, t, "", count))
            continue
        if kind not in ("fault", "heartbeat-loss") or not what or math.isnan(t):
            raise InputError(f"--inject {text}: expected fault:JOINT@T, heartbeat-loss:JOINT@T or drop-sync:N[@T] "
                             "(T in seconds of trajectory time)")
        if what not in joints:
            raise InputError(f"--inject {text}: {what!r} is not a recorded joint; use one of {list(joints)}")
        out.append(Injection(kind, t, what))
    return tuple(out)
