"""A scenario run as the report's figures need it, from memory or from files.

``sysid scenario -o run.mcap`` stores the log as a dataset (q, dq, commanded θ_m as the
reference, τ_ext true and estimated). The admittance's own signals — the variable reference
θ_d of eq. 22, the switching coefficient α of eq. 20 and the damping B_v — are not dataset
channels, so the demo writes them beside the MCAP file as ``<run>.admittance.csv``
(:func:`write_admittance_csv`): ``t, <joint>.theta_d [rad], <joint>.alpha [-],
<joint>.damping [N·m·s/rad]`` for each admitted joint. :func:`load_scenario_run` reads both;
without the CSV the figures show θ_m only.

Scenario keys name what the paper compares, as each registered scenario defines them
(:mod:`sysid.scenarios`): ``alpha_on``/``alpha_off`` (Fig. 9), ``handshake_variable``/``handshake_fixed``
(Fig. 11-16), ``hug_0.5``/``hug_0.3`` (Fig. 18-20).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sysid.errors import DatasetError, InputError

__all__ = ["CHATTER_LIMIT_DEG_S", "ScenarioRun", "admittance_csv_path", "chatter", "load_scenario_run", "scenario_key",
           "scenario_run_from_result", "write_admittance_csv"]

#: Above this, a joint's velocity alternates or steps from tick to tick (see :func:`chatter`) [deg/s].
CHATTER_LIMIT_DEG_S = 5.0

_KINDS = ("theta_d", "alpha", "damping")


def scenario_key(spec: dict[str, Any]) -> str:
    """The comparison key of a scenario spec (a :class:`~sysid.scenarios.ScenarioSpec` as a dict), as its
    registered scenario defines it (:meth:`sysid.scenarios.Scenario.key_of`).

    >>> scenario_key({"name": "hug", "target_width": 0.3})
    'hug_0.3'

    Raises:
        InputError: the spec names no registered scenario.
    """
    from sysid.scenarios.registry import get_scenario, scenario_names

    name = spec.get("name")
    if name not in scenario_names():
        raise InputError(f"unknown scenario {name!r} in a scenario log; expected one of {list(scenario_names())}")
    return get_scenario(name).key_of(spec)


@dataclass(frozen=True, eq=False)
class ScenarioRun:
    """One interaction run, one row per 10 ms control period.

    Attributes:
        key: comparison key (:func:`scenario_key`).
        spec: the scenario spec as a dict (name, alpha, reference, target_width, ...).
        metrics: the scenario's figures (``ScenarioResult.metrics``).
        joints: (n,) joint names of the columns of q, dq, q_cmd, tau_ext_*.
        admitted: (m,) names of the joints the admittance moves (columns of theta_d, alpha, damping).
        t: (K,) time from the start [s].
        q: (K, n) measured positions [rad]; dq: (K, n) measured velocities [rad/s].
        q_cmd: (K, n) commanded positions θ_m [rad].
        tau_ext_est: (K, n) observer estimate τ̂_ext [N·m]; tau_ext_true: (K, n) the person's torque [N·m].
        theta_d: (K, m) variable reference θ_d [rad], or None when not stored.
        alpha: (K, m) switching coefficient of eq. 20, or None.
        damping: (K, m) damping B_v [N·m·s/rad], or None.
        source: where the run came from (file path or ``memory``).
        goal: the run's goal as a dict (``met``, ``what``, ``value``, ``limit``, ``sense``), or None
            when the run has none (or its file predates goals).
    """

    key: str
    spec: dict[str, Any]
    metrics: dict[str, Any]
    joints: tuple[str, ...]
    admitted: tuple[str, ...]
    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    q_cmd: np.ndarray
    tau_ext_est: np.ndarray
    tau_ext_true: np.ndarray
    theta_d: np.ndarray | None = None
    alpha: np.ndarray | None = None
    damping: np.ndarray | None = None
    source: str = "memory"
    goal: dict[str, Any] | None = None

    def __post_init__(self) -> None:
        k, n = self.q.shape
        for name in ("dq", "q_cmd", "tau_ext_est", "tau_ext_true"):
            if getattr(self, name).shape != (k, n):
                raise InputError(f"scenario run {self.key}: {name} has shape {getattr(self, name).shape}, "
                                 f"expected ({k}, {n})")
        missing = [j for j in self.admitted if j not in self.joints]
        if missing:
            raise InputError(f"scenario run {self.key}: admitted joints {missing} are not among {list(self.joints)}")

    def column(self, joint: str) -> int:
        """Column index of a joint in q, dq, q_cmd and tau_ext_*."""
        return self.joints.index(joint)


def scenario_run_from_result(result) -> ScenarioRun:
    """The run of a :class:`sysid.scenarios.ScenarioResult` (in memory, e.g. in a notebook)."""
    log = result.log
    spec = result.spec.as_dict()
    goal = None if result.goal is None else result.goal.to_dict()
    return ScenarioRun(scenario_key(spec), spec, dict(result.metrics), tuple(result.joints),
                       tuple(result.joints[i] for i in log.admitted), log.t - log.t[0], log.q, log.dq, log.q_cmd,
                       log.tau_ext_est, log.tau_ext_true, log.theta_d, log.alpha, log.damping, goal=goal)


def admittance_csv_path(mcap_path: str | Path) -> Path:
    """``run.mcap`` -> ``run.admittance.csv`` (same folder)."""
    path = Path(mcap_path)
    return path.with_name(path.stem + ".admittance.csv")


def write_admittance_csv(result, path: str | Path) -> Path:
    """Write θ_d, α and B_v of a :class:`sysid.scenarios.ScenarioResult` as CSV, atomically."""
    from sysid.atomic import atomic_write_text

    log = result.log
    names = [result.joints[i] for i in log.admitted]
    header = ["t"] + [f"{j}.{kind}" for kind in _KINDS for j in names]
    table = np.column_stack([log.t - log.t[0], log.theta_d, log.alpha, log.damping])
    lines = [",".join(header)] + [",".join(f"{v:.12g}" for v in row) for row in table]
    return atomic_write_text(path, "\n".join(lines) + "\n")


def _read_admittance_csv(path: Path, admitted: tuple[str, ...], k: int) -> dict[str, np.ndarray]:
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
        header = lines[0].split(",")
        table = np.array([[float(v) for v in line.split(",")] for line in lines[1:] if line.strip()])
    except (OSError, IndexError, ValueError) as exc:
        raise DatasetError(f"{path}: unreadable admittance CSV ({type(exc).__name__}); re-run sysid demo") from None
    want = ["t"] + [f"{j}.{kind}" for kind in _KINDS for j in admitted]
    if header != want or table.shape != (k, len(want)):
        raise DatasetError(f"{path}: expected columns {want} and {k} rows, got {header} and {table.shape[0]} rows; "
                           "it belongs to another run")
    m = len(admitted)
    return {kind: table[:, 1 + i * m: 1 + (i + 1) * m] for i, kind in enumerate(_KINDS)}


def load_scenario_run(mcap_path: str | Path, dataset=None) -> ScenarioRun:
    """Read a scenario MCAP (and its admittance CSV when present).

    Args:
        mcap_path: the file ``sysid scenario -o`` or ``sysid demo`` wrote.
        dataset: the already-read :class:`sysid.dataset.Dataset` of that file, to skip reading it again.

    Raises:
        DatasetError: the file is not a scenario log or its CSV does not match it.
    """
    path = Path(mcap_path)
    if dataset is None:
        from sysid.dataset import read_dataset

        dataset = read_dataset(path)
    meta = dataset.metadata
    if meta.get("source") != "scenario" or "scenario" not in meta:
        raise DatasetError(f"{path}: not a scenario log (metadata source {meta.get('source')!r}); "
                           "give a file written by sysid scenario -o")
    if dataset.tau_ext_est is None or dataset.tau_ext_true is None or dataset.q_ref is None:
        raise DatasetError(f"{path}: scenario log lacks tau_ext_est/tau_ext_true/reference channels")
    spec = dict(meta["scenario"])
    admitted = tuple(meta.get("admitted_joints", ()))
    extra: dict[str, np.ndarray | None] = {kind: None for kind in _KINDS}
    csv = admittance_csv_path(path)
    if csv.is_file():
        extra.update(_read_admittance_csv(csv, admitted, dataset.n_samples))
    metrics = {k: v for k, v in (meta.get("metrics") or {}).items()}
    return ScenarioRun(scenario_key(spec), spec, metrics, tuple(dataset.names), admitted, np.asarray(dataset.t),
                       np.asarray(dataset.q), np.asarray(dataset.dq), np.asarray(dataset.q_ref),
                       np.asarray(dataset.tau_ext_est), np.asarray(dataset.tau_ext_true), extra["theta_d"],
                       extra["alpha"], extra["damping"], str(path), meta.get("goal"))


def chatter(run: ScenarioRun, window_s: float = 1.0) -> dict[str, tuple[float, float]]:
    """Tick-to-tick roughness of each admitted joint: the worst 1 s RMS of θ̇_k − (θ̇_{k−1} + θ̇_{k+1})/2.

    A smooth motion gives almost nothing (a 1 Hz, 50 deg/s swing sampled at 100 Hz: ~0.1 deg/s);
    a velocity that alternates sample to sample — the 10 ms loop oscillating at its Nyquist
    frequency — gives about its amplitude, and repeated velocity steps give about half their
    size. Values above :data:`CHATTER_LIMIT_DEG_S` are flagged.

    Returns:
        joint → (worst windowed RMS [deg/s], centre time of that window [s]).
    """
    out: dict[str, tuple[float, float]] = {}
    if run.t.size < 5:
        return out
    dt = float(np.median(np.diff(run.t)))
    width = max(3, int(round(window_s / dt)))
    kernel = np.ones(width) / width
    for joint in run.admitted:
        dq = run.dq[:, run.column(joint)]
        hf = dq[1:-1] - 0.5 * (dq[:-2] + dq[2:])
        rms = np.sqrt(np.convolve(hf**2, kernel, mode="valid")) if hf.size >= width else np.sqrt([np.mean(hf**2)])
        k = int(np.argmax(rms))
        out[joint] = (float(np.degrees(rms[k])), float(run.t[min(k + width // 2 + 1, run.t.size - 1)]))
    return out
