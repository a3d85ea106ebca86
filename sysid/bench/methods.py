"""What the closed-loop methods cost: ``sysid fit --method idim-iv|didim`` against ``--method ols``.

One simulated recording of the bundled default robot (its default joints; the built-in drives,
whose gains the metadata states; default sensor noise), then the three fits of it with the
same settings (the rate's fixed cut-off, no prior: what the methods add, not what
cross-validation costs, which all three share), alternating ``repeats`` times so that all three see the same
machine load; the best time of each. The figures are the ratios of the closed-loop methods'
wall times over the least-squares fit's: each includes the least-squares fit it starts from,
its closed-loop replays (one per IDIM-IV iteration, one per DIDIM line-search trial) and the
fits of its iterates. The details give each time, the iterations, whether each converged and
the seconds one replay takes (the recording's own simulation time, for scale).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

from sysid.estimation.pipeline import FitSettings

__all__ = ["methods_bench"]

_SETTINGS = FitSettings(cutoff_hz=None, prior=0.0)


def _record(robot, seconds: float, path: Path) -> float:
    from sysid.acquisition import SimSettings, record_sim, sine_trajectory

    traj = sine_trajectory(robot, seconds, rate=100.0, ramp=1.0)
    return record_sim(robot, traj, path, SimSettings(rate=100.0)).wall_time


def methods_bench(robot, seconds: float, workdir: Path, repeats: int) -> tuple[dict, dict]:
    """``idim_iv_over_ols`` and ``didim_over_ols`` on a ``seconds`` recording (module docstring).

    Returns:
        The two ratios, and the details (times [s], iterations, convergence, replay time).
    """
    from sysid.pipeline.fit_job import run_fit
    from sysid.pipeline.method_options import MethodOptions

    log = workdir / "methods.mcap"
    record_s = _record(robot, seconds, log)
    times: dict[str, list[float]] = {m: [] for m in ("ols", "idim-iv", "didim")}
    info: dict[str, dict] = {}
    for _ in range(repeats):
        for method in times:
            out = workdir / f"methods_{method}.json"
            start = time.perf_counter()
            run_fit(robot, [log], [], _SETTINGS, out, progress=False, method=MethodOptions(method))
            times[method].append(time.perf_counter() - start)
            info[method] = json.loads(out.read_text())["fit"].get("method", {"name": "ols"})
    best = {m: min(t) for m, t in times.items()}
    detail = {"log_s": seconds, "rate_hz": 100.0, "joints": len(robot.joints), "record_wall_s": record_s,
              "fit_s": best, **{f"{m}_iterations": info[m].get("iterations") for m in ("idim-iv", "didim")},
              **{f"{m}_converged": info[m].get("converged") for m in ("idim-iv", "didim")},
              "settings": "cut-off: the rate's default; prior: none",
              "what": "wall time of run_fit (library call) per method, best of the repeats"}
    return {"idim_iv_over_ols": best["idim-iv"] / best["ols"], "didim_over_ols": best["didim"] / best["ols"]}, detail
