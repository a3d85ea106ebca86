"""A small reader of the Kinova Gen3 real logs (../shared/real/kinova_gen3/, see its README)."""

from __future__ import annotations

import csv
import gzip
import os
from pathlib import Path

import numpy as np
import pytest

__all__ = ["KINOVA_DT", "kinova_dir", "load_kinova", "require_kinova", "urdf_torque"]

#: Sample time [s]: ``Time`` is a sample index; position differences over velocity give 0.9864 ms.
KINOVA_DT: float = 0.0009864


def kinova_dir() -> Path:
    """<repo root>.parent/shared/real/kinova_gen3, or $SYSID_REAL_DIR/kinova_gen3."""
    base = os.environ.get("SYSID_REAL_DIR")
    root = Path(base) if base else Path(__file__).resolve().parents[2].parent / "shared" / "real"
    return root / "kinova_gen3"


def require_kinova() -> Path:
    """The folder, or skip the test with the reason."""
    folder = kinova_dir()
    if not (folder / "RunTrajectory1.csv.gz").is_file():
        pytest.skip(f"Kinova Gen3 real logs not found in {folder} (set SYSID_REAL_DIR to the folder holding "
                    "kinova_gen3/)")
    return folder


def load_kinova(name: str) -> dict[str, np.ndarray]:
    """Columns ``q, dq, current, torque`` (N, 7) of one log (SI; torque = the link-side sensors)."""
    path = require_kinova() / f"{name}.csv.gz"
    with gzip.open(path, "rt", newline="") as handle:
        reader = csv.reader(handle)
        header = next(reader)
        rows = np.array([[float(x) if x not in ("", "nan") else np.nan for x in row] for row in reader])
    col = {h: i for i, h in enumerate(header)}

    def block(prefix: str) -> np.ndarray:
        return rows[:, [col[f"{prefix}{k}"] for k in range(1, 8)]]

    return {"q": block("Position"), "dq": block("Velocity"), "current": block("Cur"), "torque": block("Torque")}


def urdf_torque():
    """``(q, dq, ddq) -> (M, 7)`` joint torques [N·m] of gen3_7dof.urdf (pinocchio's RNEA)."""
    import pinocchio as pin

    model = pin.buildModelFromUrdf(str(require_kinova() / "gen3_7dof.urdf"))
    data = model.createData()

    def torque(q, dq, ddq):
        return np.stack([pin.rnea(model, data, a, b, c) for a, b, c in zip(q, dq, ddq)])

    return torque
