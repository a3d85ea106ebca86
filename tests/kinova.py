"""The real Kinova Gen3 logs of ``shared/real/kinova_gen3`` as sysid datasets, for tests and benchmarks.

A small loader of our own (the CSVs' ``Time`` is a sample index and their joints are
continuous; ``sysid import`` learns both separately): the sample time comes from the log
itself is taken as the feedback's nominal 1 ms, stale rows (every
position repeated from the previous row) are replaced by linear interpolation between their
fresh neighbours, and the torque is either ``TorqueCur`` (N·K·I, all joints) or the joint
torque sensors ``Torque1..6`` (joint 7's sensor is dead, so joint 7 is locked and kept in the
dataset as an unidentified column).
"""

from __future__ import annotations

import gzip
import os
from pathlib import Path

import numpy as np

__all__ = ["real_dir", "TRAIN_CURRENT", "TRAIN_TORQUE", "VALIDATE", "load_csv", "write_datasets", "motors_yaml"]

TRAIN_CURRENT = ("RunTrajectory1", "Trajectory1", "RecordTrajectory_quadratic")
TRAIN_TORQUE = ("RunTrajectory1", "RecordTrajectory_quadratic")  # Trajectory1's torque columns are all zero
VALIDATE = ("opti_traj_testing1", "opti_traj_testing2")
JOINTS = tuple(f"joint_{k}" for k in range(1, 8))


def real_dir() -> Path | None:
    """``$SYSID_REAL_DIR/kinova_gen3`` or ``<repo>/../shared/real/kinova_gen3``; None when absent."""
    root = Path(os.environ["SYSID_REAL_DIR"]) if os.environ.get("SYSID_REAL_DIR") else \
        Path(__file__).resolve().parents[1].parent / "shared" / "real"
    path = root / "kinova_gen3"
    return path if (path / "gen3_7dof.urdf").is_file() else None


def _interpolate_stale(x: np.ndarray, stale: np.ndarray) -> np.ndarray:
    fresh = np.flatnonzero(~stale)
    idx = np.arange(len(x))
    return np.column_stack([np.interp(idx, fresh, x[fresh, j]) for j in range(x.shape[1])])


def load_csv(path: Path, torque: str = "current"):
    """One log as a :class:`sysid.dataset.Dataset` of the 7 joints.

    Args:
        path: a ``*.csv.gz`` of the Kinova folder.
        torque: ``"current"`` (TorqueCur = N·K·I) or ``"sensor"`` (Torque1..7).
    """
    from sysid.dataset import Dataset

    with gzip.open(path, "rt") as handle:
        header = handle.readline().strip().split(",")
        data = np.loadtxt(handle, delimiter=",")
    col = {name: i for i, name in enumerate(header)}

    def block(prefix: str) -> np.ndarray:
        return data[:, [col[f"{prefix}{k}"] for k in range(1, 8)]]

    q, dq = block("Position"), block("Velocity")
    tau = block("TorqueCur" if torque == "current" else "Torque")
    stale = np.zeros(len(q), dtype=bool)
    stale[1:] = np.all(q[1:] == q[:-1], axis=1)
    stale[0] = False
    q, dq, tau = (_interpolate_stale(x, stale) for x in (q, dq, tau))
    # the nominal 1 kHz of the arm's feedback: position steps against the measured velocity give
    # 1.000-1.014 ms per file, within the jitter that the stale rows show
    dt = 1e-3
    t = dt * np.arange(len(q))
    meta = {"source": str(path.name), "sample_time_s": dt, "stale_rows_interpolated": int(stale.sum()),
            "torque": torque}
    return Dataset(t=t, q=q, dq=dq, current=np.zeros_like(q), tau=tau, names=JOINTS, metadata=meta)


def motors_yaml(directory: Path) -> Path:
    """A motors file giving the continuous joints position limits (±4π), nothing else."""
    path = directory / "gen3_motors.yaml"
    lines = ["joints:"] + [f"  {j}:\n    limits: {{lower: -12.566, upper: 12.566}}" for j in JOINTS]
    path.write_text("\n".join(lines) + "\n")
    return path


def write_datasets(directory: Path, names, torque: str = "current") -> list[Path]:
    """Write the named logs as ``.mcap`` datasets into directory; returns their paths."""
    from sysid.dataset import write_dataset

    src = real_dir()
    out = []
    for name in names:
        target = directory / f"{name}_{torque}.mcap"
        if not target.exists():
            write_dataset(load_csv(src / f"{name}.csv.gz", torque), target)
        out.append(target)
    return out
