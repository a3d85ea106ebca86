"""The import graph between sysid's subpackages follows the layers of ARCHITECTURE.md.

Every ``import`` and ``from ... import`` of every module under sysid/ is read with ``ast``
(module level and inside functions: a lazy import is an import), and so is every string that
names a sysid module exactly (the lazy-export tables of ``__init__`` files, ``importlib``). Each
is mapped to the subpackage it comes from and the subpackage it reaches; an edge between two
different subpackages must be listed in :data:`ALLOWED` with the reason the lower layer serves
the upper one. A failure names the importing file and line.

The layers, low to high (an edge may only point down, never sideways or up)::

    model  signals  dataset  render              descriptions, filters, the log format, figure/HTML blocks
    regressor  kinematics                        built on the robot model
    collision                                    shapes and clearance of the robot model
    excitation  acquisition  estimation          the stages that design, record and fit
    export                                       the identified parameters as files
    runtime                                      controllers that run on a robot
    validation                                   observer replays against recorded logs
    scenarios                                    the paper's experiments on the simulated robot, a registry
    report                                       figures and HTML of a run folder
    pipeline                                     what chains stages (demo, reach run, fit job)
    bench                                        measurements of everything above
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SYSID = ROOT / "sysid"

#: Layer of each subpackage (higher numbers may import lower ones, as listed in ALLOWED).
LAYERS: dict[str, int] = {
    "model": 0, "signals": 0, "dataset": 0, "render": 0,
    "regressor": 1, "kinematics": 1,
    "collision": 2,
    "excitation": 3, "acquisition": 3, "estimation": 3,
    "export": 4,
    "runtime": 5,
    "validation": 6,
    "scenarios": 7,
    "report": 8,
    "pipeline": 9,
    "bench": 10,
}
_STAGES = tuple(sorted(set(LAYERS) - {"pipeline", "bench"}))

#: (importer, imported) → why the importer needs it. Nothing else may cross a subpackage boundary.
ALLOWED: dict[tuple[str, str], str] = {
    ("regressor", "model"): "Y(q, dq, ddq) is evaluated on the robot's pinocchio model and joints",
    ("kinematics", "model"): "arm chains and DH tables are read off the robot description",
    ("collision", "model"): "collision shapes are the robot's links and meshes",
    ("excitation", "model"): "a design respects the robot's joint limits",
    ("excitation", "regressor"): "the excitation criterion is the base regressor's condition number (eq. 8-10)",
    ("excitation", "collision"): "the optimiser keeps the arms clear (clearance constraint)",
    ("acquisition", "model"): "the simulated plant and the importers are built for a robot",
    ("acquisition", "regressor"): "the plant's friction torque uses the regressor's friction law",
    ("acquisition", "dataset"): "recorder and importers write the dataset format",
    ("acquisition", "collision"): "record refuses a trajectory whose arms collide",
    ("estimation", "model"): "the fit is of a robot; its consistency check is the model's pseudo-inertia",
    ("estimation", "regressor"): "the fit solves on the regressor's normal equations (eq. 7)",
    ("estimation", "signals"): "filtering and differentiation of the logged signals",
    ("estimation", "dataset"): "logs are read block by block",
    ("export", "model"): "the identified URDF/MJCF rewrite the robot description",
    ("export", "regressor"): "the engine projection maps the friction law to engine terms",
    ("runtime", "model"): "controllers run on the robot model",
    ("runtime", "regressor"): "the identified dynamics use the regressor's friction law",
    ("runtime", "signals"): "the observer's first-order filter of the replay runs through the signals' IIR recursion",
    ("validation", "model"): "a replay runs on the robot model",
    ("validation", "regressor"): "a replay runs on the identified model (sysid.regressor.identified)",
    ("validation", "dataset"): "a replay reads a log and writes its result as a dataset",
    ("validation", "runtime"): "replays run the observer on the identified dynamics",
    ("scenarios", "model"): "a scenario loads its robot",
    ("scenarios", "kinematics"): "scenario motions are minimum-jerk profiles",
    ("scenarios", "collision"): "a scenario's motion is checked for clearance (the hug's body is a shape)",
    ("scenarios", "dataset"): "a scenario run is written as a dataset",
    ("scenarios", "acquisition"): "scenarios run the runtime against the simulated robot",
    ("scenarios", "runtime"): "the 10 ms loop of observer and admittance is the scenario",
    ("scenarios", "regressor"): "a scenario's robot takes the drives its params.json carries (IdentifiedModel)",
    ("report", "model"): "figures of a robot (the hug's arms, collision shapes)",
    ("report", "signals"): "measured torque is filtered as the fit filtered it",
    ("report", "dataset"): "the report reads the run folder's recordings",
    ("report", "regressor"): "estimated torque of the identified model",
    ("report", "collision"): "the clearance section and figure",
    ("report", "excitation"): "the report reads traj.csv",
    ("report", "estimation"): "the report checks recordings (and hashes inputs) as the fit does",
    ("report", "scenarios"): "the report iterates over the scenario registry for its sections and figures",
    ("report", "render"): "the report's figures and page are made of the render blocks",
    ("scenarios", "render"): "a scenario module draws its own figures and report section with the render blocks",
    **{("pipeline", s): "the pipeline chains the stages (and writes the report)" for s in _STAGES},
    **{("bench", s): "benchmarks time every stage and the pipeline" for s in (*_STAGES, "pipeline")},
}

#: Edges not yet mended, each pinned to the file that has it: the test fails when one of them
#: disappears (delete the entry) as well as when a new one appears.
PENDING: dict[tuple[str, str], str] = {}

_MODULE_NAME = re.compile(r"sysid(\.[A-Za-z_]\w*)+")


def _imports(path: Path, root: Path) -> list[tuple[int, str]]:
    """(line, dotted module name) of every import in a file, lazy ones and module-name strings included."""
    package = list(path.relative_to(root).parts[:-1])  # e.g. ["sysid", "runtime"]
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # relative: resolved against this file's package
                base = ".".join(package[:len(package) - node.level + 1] + ([base] if base else []))
            out.append((node.lineno, base))
            if base == "sysid":  # from sysid import estimation
                out += [(node.lineno, f"sysid.{a.name}") for a in node.names]
        elif isinstance(node, ast.Constant) and isinstance(node.value, str) and _MODULE_NAME.fullmatch(node.value):
            out.append((node.lineno, node.value))
    return out


def _edges(root: Path = ROOT) -> list[tuple[str, int, str, str]]:
    """(file relative to sysid/, line, importer subpackage, imported subpackage) of every crossing.

    The importer of a top-level module (sysid/errors.py, ...) is ``"sysid"``: those are below
    every layer and may import no subpackage; ``sysid_cli`` (the CLI) is above everything.
    """
    sysid = root / "sysid"
    out = []
    for path in sorted(sysid.rglob("*.py")):
        rel = path.relative_to(sysid)
        source = rel.parts[0] if len(rel.parts) > 1 else "sysid"
        for line, name in _imports(path, root):
            parts = name.split(".")
            if parts[0] == "sysid_cli":
                out.append((rel.as_posix(), line, source, "sysid_cli"))
            elif parts[0] == "sysid" and len(parts) > 1 and (sysid / parts[1]).is_dir() and parts[1] != source:
                out.append((rel.as_posix(), line, source, parts[1]))
    return out


def test_every_subpackage_has_a_layer():
    packages = {p.name for p in SYSID.iterdir() if (p / "__init__.py").is_file()}
    assert packages == set(LAYERS), f"give {sorted(packages ^ set(LAYERS))} a layer in LAYERS (and ARCHITECTURE.md)"


def test_allowed_edges_point_down_the_layers():
    upward = [f"{a} -> {b}" for a, b in ALLOWED if LAYERS[a] <= LAYERS[b]]
    assert not upward, f"allowed edges that are sideways or upward: {upward}"


def test_no_import_crosses_a_layer_it_may_not():
    pending_seen = set()
    bad = []
    for rel, line, source, target in _edges():
        if (source, target) in ALLOWED:
            continue
        if (rel, target) in PENDING:
            pending_seen.add((rel, target))
            continue
        bad.append(f"sysid/{rel}:{line}: {source} imports {target}")
    assert not bad, ("imports outside the allowed edges of tests/test_layers.py (move the code to the layer "
                     "that may use both, or add the edge with its reason):\n" + "\n".join(bad))
    stale = sorted(set(PENDING) - pending_seen)
    assert not stale, f"mended, remove from PENDING in tests/test_layers.py: {stale}"


@pytest.mark.parametrize("snippet, expected", [
    ("from sysid.acquisition.plant import SimulatedRobot\n", "acquisition"),
    ("def f():\n    from sysid.estimation import identify\n", "estimation"),
    ("from sysid import export\n", "export"),
    ("from ..runtime import loop\n", "runtime"),
    ("TABLE = {'x': 'sysid.validation.replay'}\n", "validation"),
    ("import sysid_cli.app\n", "sysid_cli"),
])
def test_the_scan_sees_every_form_of_import(tmp_path, snippet, expected):
    """Module-level, lazy, ``from sysid import``, relative, string-named and CLI imports are all edges."""
    for pkg in ("model", "acquisition", "estimation", "export", "runtime", "validation"):
        (tmp_path / "sysid" / pkg).mkdir(parents=True)
        (tmp_path / "sysid" / pkg / "__init__.py").write_text("from sysid.model import x  # same package\n")
    (tmp_path / "sysid" / "model" / "probe.py").write_text(snippet)
    found = [edge for edge in _edges(tmp_path) if edge[0] == "model/probe.py"]
    assert found == [("model/probe.py", snippet.count("\n"), "model", expected)]
