"""A hostile-input probe: one CLI invocation built on files a probe makes, and what it must do.

Probes live in ``tests/fuzz/probes_*.py`` modules, each exporting ``PROBES: list[Probe]``;
``tests/fuzz/test_hostile.py`` runs every one of them through :func:`tests.fuzz.harness.check_cli`
(no traceback, exit 0/2/3 as the probe expects, one error line on exit 2, no output or temporary
file left behind) and then the probe's own assertions.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["Probe"]


@dataclass(frozen=True)
class Probe:
    """One hostile invocation of ``sysid``.

    Attributes:
        name: a short unique id (the test id).
        argv: the arguments after ``sysid``; ``{tmp}`` in any of them is replaced by the probe's
            own empty folder.
        setup: makes the probe's input files in that folder (None: nothing to make).
        exit_code: the exit code the command must return (2: refused in one line; 3: ran and
            missed its goal; 0: done).
        stderr_has: substrings the stderr must contain (case-insensitive), e.g. the column name.
        outputs: paths (relative to the folder) that must not exist after a refusal; a probe
            that expects exit 0 or 3 lists the outputs that must exist instead.
        unchanged: input paths (relative) whose bytes must be identical before and after.
        check: an extra assertion on the folder after the run (e.g. no stray process, a sidecar
            still holding its old bytes), or None.
        slow: true when the probe takes more than ~2 s (runs under ``-m slow`` only).
        extra: options of the run: ``env`` (variables set for it, e.g. a lowered limit),
            ``max_stderr`` (the most characters stderr may hold), ``kept`` (files a refusal may
            leave, e.g. a recording's ``.partial`` that its message names; any other new file in
            the folder, which is also the working directory, fails a refused probe).
    """

    name: str
    argv: tuple[str, ...]
    setup: Callable[[Path], None] | None = None
    exit_code: int = 2
    stderr_has: tuple[str, ...] = ()
    outputs: tuple[str, ...] = ()
    unchanged: tuple[str, ...] = ()
    check: Callable[[Path], None] | None = None
    slow: bool = False
    extra: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not self.name or not self.argv:
            raise ValueError("a probe needs a name and an argv")
        if self.exit_code not in (0, 2, 3, 130, 143):
            raise ValueError(f"probe {self.name}: exit code {self.exit_code} is not one sysid returns on purpose")
