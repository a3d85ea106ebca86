"""``sysid excite`` of one long design written at 1 kHz against the same design at 100 Hz.

The design is the continuous windowed Fourier series; the output rate only says where it is
sampled. Its costly checks (torque limits, clearance, the excitation's quality, the optimiser's
shrinking) run on a grid of at most 10 ms whatever the rate
(:func:`sysid.excitation.window.check_rows`), so the 1 kHz run costs the 100 Hz one plus the
ten times more samples it builds, checks for position, velocity and acceleration, and writes.
``excite_1khz_over_100hz`` is the 1 kHz wall time over the 100 Hz one (target ``<= 2``), each the
minimum over ``repeats`` child processes, the two rates alternating (same machine load).
"""

from __future__ import annotations

from pathlib import Path

from sysid.bench.memory import run_child, sysid_command
from sysid.bench.record_memory import periods_for
from sysid.errors import InputError

__all__ = ["excite_rate_ratio"]

RATES_HZ = (100.0, 1000.0)


def excite_rate_ratio(robot_name: str, seconds: float, workdir: Path, repeats: int = 1) -> tuple[dict, dict]:
    """Wall time of ``sysid excite --rate 1000`` over ``--rate 100`` for one design of ``seconds``.

    Args:
        robot_name: a bundled robot (all its joints move: ``--joints all``, the random preset).
        seconds: design duration [s], > 0.
        workdir: folder for the written designs (removed after each run).
        repeats: child runs per rate (the minimum counts), >= 1.

    Returns:
        ``{"excite_1khz_over_100hz": ratio}`` and the details (per rate: seconds of every run,
        peak RSS, samples written).

    Raises:
        InputError: a duration <= 0 or repeats < 1. BenchError: a command failed.
    """
    if not seconds > 0.0 or repeats < 1:
        raise InputError(f"excite bench: expected a duration > 0 s and repeats >= 1, got {seconds!r}, {repeats!r}")
    periods = periods_for(seconds)
    runs: dict[float, list] = {rate: [] for rate in RATES_HZ}
    for _ in range(repeats):
        for rate in RATES_HZ:
            out = workdir / f"excite_{rate:g}hz.csv"
            runs[rate].append(run_child(sysid_command(
                "excite", robot_name, "--joints", "all", "--preset", "random", "--periods", str(periods),
                "--rate", f"{rate:g}", "-q", "-o", str(out))))
            for written in (out, out.with_suffix(".json")):
                written.unlink(missing_ok=True)
    best = {rate: min(r.seconds for r in runs[rate]) for rate in RATES_HZ}
    detail = {"design_s": seconds, "periods": periods, "robot": robot_name,
              **{f"{rate:g}hz": {"seconds": [r.seconds for r in runs[rate]],
                                 "peak_rss_mb": max(r.peak_rss_mb for r in runs[rate])} for rate in RATES_HZ},
              "how": f"python -m sysid_cli.app excite {robot_name} --joints all --preset random --periods {periods} "
                     "--rate 100|1000 (child processes, alternating; minimum of each)"}
    return {"excite_1khz_over_100hz": best[RATES_HZ[1]] / best[RATES_HZ[0]]}, detail
