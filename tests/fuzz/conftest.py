"""Print how many fuzz inputs were tried and how many failed, per target, at the end of the run."""

from __future__ import annotations


def pytest_terminal_summary(terminalreporter, exitstatus, config):  # noqa: ANN001 - pytest hook
    from tests.fuzz.harness import COUNTS

    if not COUNTS:
        return
    terminalreporter.section("fuzz inputs")
    for key in sorted(COUNTS):
        terminalreporter.write_line(f"{key}: {COUNTS[key]}")
