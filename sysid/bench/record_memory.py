"""Peak RSS of ``sysid record`` at 1 kHz on a short and a ten times longer design.

Each recording is the user's two commands, in child processes (:func:`sysid.bench.memory.run_child`):
``sysid excite ROBOT --joints all --preset random --periods P`` then ``sysid record ROBOT
--joints all TRAJ --rate 1000``. The design is written at ``excite_rate`` (100 Hz by default):
the recorder samples the trajectory's quintic interpolation at every driver tick, so the
recording is at 1 kHz whatever the knot rate, and the ratio measures the recorder, not the
excitation. ``record_rss_ratio`` is the long recording's peak RSS over the short one's
(target ``<= 1.1``: the recorder streams, its memory does not follow the duration).
"""

from __future__ import annotations

import math
from pathlib import Path

from sysid.bench.memory import run_child, sysid_command
from sysid.errors import InputError

__all__ = ["record_rss_pair", "periods_for"]

_PERIOD_S = 2.0 * math.pi / 1.57  # the default fundamental's period [s]
_WINDOWS_S = _PERIOD_S  # the two rest windows, half a period each [s]


def periods_for(seconds: float) -> int:
    """Whole periods of the default series making a design of about ``seconds`` (>= 1)."""
    return max(1, round((seconds - _WINDOWS_S) / _PERIOD_S))


def _record_peak(robot_name: str, seconds: float, workdir: Path, excite_rate: float) -> dict:
    traj = workdir / f"record_{seconds:g}s.csv"
    periods = periods_for(seconds)
    excite = run_child(sysid_command("excite", robot_name, "--joints", "all", "--preset", "random", "--periods",
                                     str(periods), "--rate", f"{excite_rate:g}", "-q", "-o", str(traj)))
    out = workdir / f"record_{seconds:g}s.mcap"
    record = run_child(sysid_command("record", robot_name, "--joints", "all", str(traj), "--rate", "1000", "-q",
                                     "-o", str(out)), timeout_s=max(3600.0, 4.0 * seconds))
    detail = {"design_s": seconds, "periods": periods, "excite_rate_hz": excite_rate, "excite_s": excite.seconds,
              "record_s": record.seconds, "peak_rss_mb": record.peak_rss_mb,
              "file_mb": out.stat().st_size / 2**20}
    out.unlink()
    return detail


def record_rss_pair(robot_name: str, short_s: float, long_s: float, workdir: Path,
                    excite_rate: float = 100.0) -> tuple[dict, dict]:
    """Peak RSS of two 1 kHz recordings of ``short_s`` and ``long_s`` designs, and their ratio.

    Args:
        robot_name: a bundled robot (all its joints are recorded).
        short_s, long_s: design durations [s], ``0 < short_s < long_s``.
        workdir: folder for the designs and recordings (each recording removed after it is measured).
        excite_rate: knot rate of the designs [Hz].

    Returns:
        ``{"record_rss_ratio": long/short}`` and the details of both runs.

    Raises:
        InputError: durations out of order. BenchError: a command failed.
    """
    if not 0.0 < short_s < long_s:
        raise InputError(f"record bench: expected 0 < short < long design seconds, got {short_s!r}, {long_s!r}")
    short = _record_peak(robot_name, short_s, workdir, excite_rate)
    long = _record_peak(robot_name, long_s, workdir, excite_rate)
    detail = {"short": short, "long": long,
              "how": f"os.wait4 ru_maxrss of `python -m sysid_cli.app record {robot_name} --joints all TRAJ "
                     "--rate 1000` after `excite --preset random --periods P`"}
    return {"record_rss_ratio": long["peak_rss_mb"] / short["peak_rss_mb"]}, detail
