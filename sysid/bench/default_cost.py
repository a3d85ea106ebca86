"""What the data-chosen defaults cost: ``sysid fit`` with defaults against the fit given the options they chose.

For each log length, in child processes as a user runs them (``python -m sysid_cli.app fit ever6
LOG --joints all``, ``--workers auto``): the defaults (cut-off, prior and delay chosen by
cross-validation) once, their process tree watched (its most processes at once and its largest
summed PSS, :func:`sysid.bench.memory.tree_pss_mb`); then the same fit given ``--cutoff C --prior
W --delay D --prior-metric M`` read from the defaults' params.json and the defaults again,
alternating ``repeats`` times, unwatched; the best time of each. The timed runs are not watched because reading a
process's ``smaps_rollup`` walks its page tables under its memory map's lock, every 50 ms: work on
the cores the defaults' workers use, and a wait for their ``mmap`` calls, which a one-process
explicit fit on a 2-core machine does not meet. The two params.json must hold the same fitted
samples and the same parameters to :data:`PARAMETER_RTOL` relative, else the run fails (a ratio
of two different fits would mean nothing).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from sysid.bench.data import SyntheticLog, write_synthetic_log
from sysid.bench.memory import run_child, run_child_sampled, sysid_command
from sysid.errors import BenchError

__all__ = ["PARAMETER_RTOL", "default_over_explicit", "given_delay", "given_prior_metric"]

#: Largest relative difference of any parameter between the two fits (the same sums and QP:
#: rounding only; a different sample set moves parameters by 1e-4 and more).
PARAMETER_RTOL = 1e-9


def _params(path: Path) -> tuple[int, np.ndarray, dict]:
    data = json.loads(path.read_text())
    values = np.array([p["value"] for p in data["parameters"]], dtype=float)
    return int(data["fit"]["n_samples"]), values, data["fit"]


def given_delay(fit: dict) -> str:
    """The ``--delay`` value that gives the delay the defaults chose (``off`` for none)."""
    delay = float((fit.get("delay") or {}).get("delay_s") or 0.0)
    return "off" if delay == 0.0 else f"{delay!r}"


def given_prior_metric(fit: dict) -> str:
    """The ``--prior-metric`` that gives the prior the defaults chose: ``entropic`` where their gate
    opened (one-way training data, ``fit.selection.prior_metric``), else ``euclidean``."""
    return "entropic" if (fit.get("selection") or {}).get("prior_metric") == "entropic" else "euclidean"


def _load() -> float:
    return round(os.getloadavg()[0], 2)


def default_over_explicit(robot, seconds: float, workdir: Path, repeats: int, rate_hz: float = 1000.0) -> dict:
    """The defaults' wall time over the explicit twin's on a synthetic log of ``seconds`` (all joints).

    Returns:
        ``ratio`` (best default time / best explicit time), both times [s], the chosen cut-off
        and prior, the samples fitted by each, the largest parameter difference (relative), the
        defaults' peak process count and tree PSS [MB], the load average before and after.

    Raises:
        BenchError: a fit failed, or the two fits differ in samples or parameters.
    """
    log = SyntheticLog(seconds, rate_hz, seed=1)
    path = write_synthetic_log(robot, log, workdir / f"fit_{seconds:g}s.mcap")
    base = ["fit", robot.name, str(path), "--joints", "all", "--json"]
    default_out, explicit_out = workdir / f"default_{seconds:g}s.json", workdir / f"explicit_{seconds:g}s.json"
    load_before = _load()
    timeout = max(600.0, 2 * seconds)
    watched = run_child_sampled(sysid_command(*base, "-o", str(default_out)), timeout_s=timeout)
    n_default, phi_default, fit = _params(default_out)
    cutoff, prior = fit["preprocessing"]["cutoff_hz"], fit["selection"]["prior"]
    delay = given_delay(fit)
    explicit = sysid_command(*base, "--cutoff", f"{cutoff!r}", "--prior", f"{prior!r}", "--delay", delay,
                             "--prior-metric", given_prior_metric(fit), "-o", str(explicit_out))
    times: dict[str, list[float]] = {"default": [], "explicit": []}
    for _ in range(repeats):
        times["explicit"].append(run_child(explicit, timeout_s=timeout).seconds)
        times["default"].append(run_child(sysid_command(*base, "-o", str(default_out)), timeout_s=timeout).seconds)
    n_explicit, phi_explicit, _ = _params(explicit_out)
    n_again, phi_again, _ = _params(default_out)
    if n_again != n_default or not np.array_equal(phi_again, phi_default):
        raise BenchError(f"{seconds:g} s log: two runs of the defaults fitted {n_default} and {n_again} samples, or "
                         "different parameters: the choice is not deterministic")
    diff = float(np.max(np.abs(phi_default - phi_explicit) / np.maximum(np.abs(phi_explicit), 1e-300)))
    if n_default != n_explicit or diff > PARAMETER_RTOL:
        raise BenchError(f"{seconds:g} s log: the defaults fitted {n_default} samples and --cutoff {cutoff} --prior "
                         f"{prior} {n_explicit}, parameters {diff:.2e} apart (relative): not the same fit")
    path.unlink()
    best_default, best_explicit = min(times["default"]), min(times["explicit"])
    return {"log_s": seconds, "samples_raw": log.n_samples, "samples_fitted": n_default, "cutoff_hz": cutoff,
            "prior": prior, "delay": delay, "default_s": best_default, "explicit_s": best_explicit,
            "ratio": best_default / best_explicit, "max_parameter_rel_diff": diff, "times_s": times,
            "scored_samples": fit["selection"].get("scored_samples"),
            "default_peak_processes": watched.peak_processes, "default_peak_tree_pss_mb": watched.peak_tree_pss_mb,
            "load_average_before": load_before, "load_average_after": _load()}
