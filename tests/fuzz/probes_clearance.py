"""Probes of "one rule for ok": a clearance check passes only against the threshold asked for.

The optimiser's margin and the check's threshold are one number (``--clearance``); a design
that misses it is written (nothing touches) and reported as missed with exit 3, never "ok".
Each probe carries the exact input of a finding.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from tests.fuzz.probe import Probe

__all__ = ["PROBES"]


def _clearance(folder: Path, name: str = "t.json") -> dict:
    return json.loads((folder / name).read_text())["clearance_check"]


def _missed_not_ok(folder: Path) -> None:
    c = _clearance(folder)
    assert c["ok"] is False and c["status"] == "missed", c["status"]
    assert c["threshold_m"] == 0.05 and c["min_clearance_m"] < 0.05, (c["threshold_m"], c["min_clearance_m"])


def _kept(folder: Path) -> None:
    c = _clearance(folder)
    assert c["threshold_m"] == c["margin_m"] == 0.03  # one number: the optimiser's margin is the check's threshold
    # what the check calls ok keeps the 30 mm (a design that misses it by millimetres is shrunk until it does)
    assert c["ok"] and c["status"] == "ok" and c["min_clearance_m"] >= 0.03, c


def _ur5(folder: Path) -> None:
    from tests.export.engines import ERD_ARMS, erd_robots

    shutil.copy(erd_robots() / ERD_ARMS["ur5"], folder / "ur5_robot.urdf")


def _ur5_meshes_checked(folder: Path) -> None:
    c = _clearance(folder)
    assert c["n_unchecked"] == 0 and c["n_mesh_hulls"] == 7 and c["n_pairs"] == 17, c
    assert c["min_clearance_m"] >= 0.03 and c["ok"], c


def _paper_and_huge_hand(folder: Path) -> None:
    from sysid.excitation import excite
    from sysid.model import load_robot

    excite(load_robot("ever6"), folder / "e.csv")  # the paper trajectory: clear of the bundled capsules
    (folder / "big.yaml").write_text("mode: extend\nlinks:\n  r_link6:\n"
                                     "    - {name: huge, sphere: {radius: 0.5, center: [0, 0, 0]}}\n")


PROBES: list[Probe] = [
    # the paper trajectory (kept unchanged by `--preset optimized --clearance 0.05`, kappa 532.5) keeps
    # 45.0 mm between the chest and the upper-arm head: against 50 mm it is missed, not "ok"
    Probe("excite-paper-clearance-50mm-missed", ("excite", "ever6", "--clearance", "0.05", "-o", "{tmp}/t.csv"),
          exit_code=3, stderr_has=("misses its clearance", "45.0 mm", "50 mm required"),
          outputs=("t.csv", "t.json"), check=_missed_not_ok),
    Probe("excite-optimized-clearance-50mm", ("excite", "ever6", "--preset", "optimized", "--clearance", "0.05",
                                              "-o", "{tmp}/t.csv"),
          exit_code=3, stderr_has=("misses its clearance", "50 mm required"), outputs=("t.csv", "t.json"),
          check=_missed_not_ok, slow=True),
    # the default 12-joint optimised design kept 28.1 mm against its own 30 mm margin and said ok
    Probe("excite-12-joint-optimized-keeps-its-margin", ("excite", "ever6", "--joints", "all", "--preset",
                                                         "optimized", "--max-iter", "20", "--time-limit", "600",
                                                         "-o", "{tmp}/t.csv"),
          exit_code=0, outputs=("t.csv", "t.json"), check=_kept, slow=True),
    # a URDF copied away from its package: the 7 meshes found and checked, nothing unchecked
    Probe("excite-copied-ur5-meshes-checked", ("excite", "{tmp}/ur5_robot.urdf", "--preset", "optimized",
                                               "-o", "{tmp}/t.csv"),
          setup=_ur5, exit_code=0, outputs=("t.csv", "t.json"), check=_ur5_meshes_checked, slow=True),
    # a collision file that names a mesh that is not there: one line, nothing written
    Probe("excite-collision-yaml-mesh-missing", ("excite", "ever6", "--collision", "{tmp}/c.yaml", "-o",
                                                 "{tmp}/t.csv"),
          setup=lambda f: (f / "c.yaml").write_text("links:\n  r_link3:\n    - {name: arm, mesh: {file: arm.stl}}\n"),
          exit_code=2, stderr_has=("mesh file 'arm.stl' not found",), outputs=("t.csv", "t.json"),
          unchanged=("c.yaml",)),
    # record checks the geometry --collision gives (extended: a 0.5 m sphere on the right hand)
    Probe("record-collision-yaml-extends-the-geometry", ("record", "ever6", "{tmp}/e.csv", "-o", "{tmp}/r.mcap",
                                                         "--collision", "{tmp}/big.yaml"),
          setup=_paper_and_huge_hand, exit_code=2, stderr_has=("collides", "r_link6/huge"),
          outputs=("r.mcap", "r.mcap.partial"), unchanged=("e.csv", "big.yaml"), slow=True),
]
