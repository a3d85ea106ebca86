"""Hostile-input probes of issue 29 (data loss, false successes, cosmetic) and issue 24's
plausibility checks, each with the input the probe that found it used.

The inputs are small and made once per session, on first use (:func:`_cached`): a 12 s
synthetic ever6 recording, a 2 s excitation trajectory, a CSV log with its current in mA. Each
probe copies what it needs into its own folder. Only a few probes run in the default suite (its
time is at its limit); the rest are ``slow``.
"""

from __future__ import annotations

import atexit
import functools
import json
import shutil
import tempfile
from pathlib import Path

from tests.fuzz.probe import Probe

ROBOT = "ever6"
N300 = "1" + "0" * 300  # a 301-digit number


@functools.lru_cache(maxsize=1)
def _folder() -> Path:
    folder = Path(tempfile.mkdtemp(prefix="sysid-probes-data-"))
    atexit.register(shutil.rmtree, folder, True)
    return folder


@functools.lru_cache(maxsize=None)
def _cached(name: str) -> Path:
    """A shared input, made on first use: rec.mcap (a 12 s synthetic ever6 recording, written in
    0.25 s chunks so that a cut keeps most of it), short.csv/.json (a 2 s excitation), log.csv
    (a CSV log with its current in mA)."""
    folder = _folder()
    if name == "rec.mcap":
        from sysid.dataset import DatasetWriter
        from sysid.model import load_robot
        from sysid.regressor.regressor import Regressor
        from tests.helpers import synthetic_dataset

        robot = load_robot(ROBOT)
        ds = synthetic_dataset(robot, Regressor(robot).nominal(), seconds=12.0, seed=5)
        with DatasetWriter(folder / name, ds.names, dict(ds.metadata)) as writer:
            for k in range(0, ds.n_samples, 100):
                writer.append(ds.t[k:k + 100], ds.q[k:k + 100], ds.dq[k:k + 100], ds.current[k:k + 100],
                              ds.tau[k:k + 100])
    elif name == "short.json":  # written beside short.csv
        _cached("short.csv")
    elif name == "short.csv":
        from sysid_cli.app import main

        assert main(["excite", ROBOT, "-o", str(folder / "short.csv"), "--preset", "random", "--periods", "1",
                     "--omega-f", "6.283", "--json"]) == 0
    elif name == "log.csv":
        _csv_log(folder / name)
    return folder / name


def _csv_log(path: Path) -> None:
    """200 rows at 100 Hz: stamps in ms, positions in degrees, currents in mA up to ±3000 (ever6's
    motors take 8.18 A at most: read as A, 360x their limit)."""
    import numpy as np

    rng = np.random.default_rng(0)
    t = np.arange(200) * 0.01
    w, phase = 2 * np.pi * rng.uniform(0.2, 0.8, 6), rng.uniform(0, 2 * np.pi, 6)
    q = np.degrees(1.5 * np.sin(w * t[:, None] + phase))
    cur = rng.uniform(-3000, 3000, (200, 6))
    joints = ("l_joint1", "l_joint2", "l_joint4", "r_joint1", "r_joint2", "r_joint4")
    lines = [",".join(["stamp", *(f"{j}_pos" for j in joints), *(f"{j}_cur" for j in joints)])]
    lines += [",".join(repr(float(v)) for v in row) for row in np.column_stack([t * 1e3, q, cur])]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def _copy(*names: str, rename: dict[str, str] | None = None):
    """A setup copying cached inputs into the probe's folder (``rename``: cached name -> new name)."""
    def setup(folder: Path) -> None:
        for name in names:
            src = _cached(name)
            shutil.copyfile(src, folder / (rename or {}).get(name, name))
    return setup


def _then(*steps):
    def setup(folder: Path) -> None:
        for step in steps:
            step(folder)
    return setup


def _write(name: str, text: str):
    def setup(folder: Path) -> None:
        (folder / name).write_text(text, encoding="utf-8")
    return setup


def _truncated(name: str, keep: float = 0.6):
    """Cut a copied recording to ``keep`` of its bytes (a killed writer, a short copy)."""
    def setup(folder: Path) -> None:
        data = _cached("rec.mcap").read_bytes()
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        (folder / name).write_bytes(data[: int(len(data) * keep)])
    return setup


def _with_metadata(name: str, **entries):
    """rec.mcap rewritten with other metadata entries (another robot, other motors)."""
    def setup(folder: Path) -> None:
        from sysid.dataset import read_dataset, write_dataset

        write_dataset(read_dataset(_cached("rec.mcap")).with_metadata(**entries), folder / name)
    return setup


def _outside_limits(folder: Path) -> None:
    """rec.mcap with r_joint1 moved 3 rad up: past its 80° limit, as --tau-ext step:r_joint1:50:1 took it."""
    from sysid.dataset import Dataset, read_dataset, write_dataset

    ds = read_dataset(_cached("rec.mcap"))
    q = ds.q.copy()
    q[:, list(ds.names).index("r_joint1")] += 3.0
    write_dataset(Dataset(t=ds.t, q=q, dq=ds.dq, current=ds.current, tau=ds.tau, names=ds.names,
                          metadata=dict(ds.metadata)), folder / "out.mcap")


def _repeated_column(folder: Path) -> None:
    """log.csv with a second l_joint1_pos column holding a constant 9.9 (the probe's input)."""
    lines = _cached("log.csv").read_text().splitlines()
    lines = [lines[0] + ",l_joint1_pos"] + [line + ",9.9" for line in lines[1:]]
    (folder / "dup.csv").write_text("\n".join(lines) + "\n")


def _seconds_log(folder: Path) -> None:
    """log.csv with its ms stamps written in seconds (read as µs with --time-unit us)."""
    lines = _cached("log.csv").read_text().splitlines()
    out = [lines[0]]
    for line in lines[1:]:
        stamp, rest = line.split(",", 1)
        out.append(f"{float(stamp) / 1000:.3f},{rest}")
    (folder / "s.csv").write_text("\n".join(out) + "\n")


def _params_warns(*fragments: str):
    def check(folder: Path) -> None:
        warnings = json.loads((folder / "p.json").read_text())["fit"]["warnings"]
        for fragment in fragments:
            assert any(fragment in w for w in warnings), (fragment, warnings)
    return check


def _motors_yaml(folder: Path) -> None:
    """ever6's motors file with every rotor inertia written 2e-5 (YAML 1.1 reads a string)."""
    import re

    from sysid.model.bundled import robot_dir

    text = (robot_dir(ROBOT) / "motors.yaml").read_text()
    (folder / "m.yaml").write_text(re.sub(r"rotor_inertia: *[0-9.e-]+", "rotor_inertia: 2e-5", text))


def _nonfinite_urdf(old: str, new: str):
    def setup(folder: Path) -> None:
        from tests.helpers import random_chain_urdf

        text = random_chain_urdf(3, seed=1)
        assert old in text
        (folder / "arm.urdf").write_text(text.replace(old, new, 1))
    return setup


def _mimic_urdf(folder: Path) -> None:
    from tests.helpers import random_chain_urdf

    text = random_chain_urdf(3, seed=1)
    head, sep, tail = text.partition('<joint name="j3"')
    assert sep
    close = tail.index("</joint>")
    (folder / "arm.urdf").write_text(head + sep + tail[:close] + '<mimic joint="j2"/>' + tail[close:])


def _short_line(folder: Path) -> None:
    assert sorted(p.name for p in folder.iterdir()) == ["short.csv", "short.json"], "nothing written"


def _fit(*extra: str, out: str = "p.json") -> tuple[str, ...]:
    return ("fit", ROBOT, *extra, "-o", f"{{tmp}}/{out}")


CSV_FLAGS = ("--time-col", "stamp", "--time-unit", "ms", "--angle-unit", "deg", "--position", "{joint}_pos",
             "--current", "{joint}_cur")

PROBES: list[Probe] = [
    # --- data loss (the default suite replays these from tests/fuzz/corpus/files/) ---
    Probe("excite-sidecar-is-environment", ("excite", ROBOT, "-o", "{tmp}/env.csv", "--environment", "{tmp}/env.json"),
          _write("env.json", '{"environment": []}\n'), stderr_has=("env.json", "input"), outputs=("env.csv",),
          unchanged=("env.json",), slow=True),
    Probe("excite-sidecar-is-params", ("excite", ROBOT, "-o", "{tmp}/run.csv"),
          _write("run.json", '{"schema": "sysid.params/1"}\n'), stderr_has=("run.json", "sidecar"),
          outputs=("run.csv",), unchanged=("run.json",), slow=True),
    Probe("excite-plot-is-sidecar", ("excite", ROBOT, "-o", "{tmp}/t.csv", "--plot", "{tmp}/t.json"),
          stderr_has=("--plot",), outputs=("t.csv", "t.json"), slow=True),
    Probe("fit-motors-out-is-input", _fit("{tmp}/rec.mcap", "--drive-gains", "sensor", "--motors-out",
                                          "{tmp}/rec.mcap"),
          _copy("rec.mcap"), stderr_has=("--motors-out", "input"), outputs=("p.json",), unchanged=("rec.mcap",),
          slow=True),
    Probe("record-partial-is-trajectory", ("record", ROBOT, "{tmp}/r.mcap.partial", "-o", "{tmp}/r.mcap"),
          _copy("short.csv", rename={"short.csv": "r.mcap.partial"}), stderr_has=("input",), outputs=("r.mcap",),
          unchanged=("r.mcap.partial",), slow=True),
    Probe("csv-repeated-column", ("import", "{tmp}/dup.csv", "--robot", ROBOT, "-o", "{tmp}/d.mcap", *CSV_FLAGS,
                                  "--current-unit", "mA"),
          _repeated_column, stderr_has=("'l_joint1_pos' twice",), outputs=("d.mcap",), unchanged=("dup.csv",),
          slow=True),
    # --- false success: truncated inputs fitted with the defaults ---
    Probe("fit-truncated-defaults", _fit("{tmp}/cut.mcap"), _truncated("cut.mcap"), exit_code=0,
          stderr_has=("truncated after byte",), outputs=("p.json",), check=_params_warns("truncated after byte")),
    Probe("fit-partial-defaults", _fit("{tmp}/r.mcap.partial"), _truncated("r.mcap.partial"), exit_code=0,
          stderr_has=("truncated after byte",), outputs=("p.json",), check=_params_warns("truncated after byte"),
          slow=True),
    Probe("fit-folder-with-truncated", _fit("{tmp}/d"), _then(_truncated("d/cut.mcap"), _copy("rec.mcap")),
          exit_code=0, stderr_has=("cut.mcap", "truncated after byte"), outputs=("p.json",),
          check=_params_warns("truncated after byte"), slow=True),
    Probe("fit-validate-truncated", _fit("{tmp}/rec.mcap", "--validate", "{tmp}/cut.mcap"),
          _then(_copy("rec.mcap"), _truncated("cut.mcap", keep=0.5)), exit_code=0,
          stderr_has=("cut.mcap", "truncated after byte"), outputs=("p.json",),
          check=_params_warns("truncated after byte"), slow=True),
    Probe("fit-flags-outside-limits", _fit("{tmp}/out.mcap"), _outside_limits, exit_code=0,
          stderr_has=("limits:", "r_joint1 reached"), outputs=("p.json",), check=_params_warns("limits: "),
          slow=True),
    # --- recordings know their robot ---
    Probe("fit-other-robot", _fit("{tmp}/other.mcap"), _with_metadata("other.mcap", robot="vsa_torso"),
          stderr_has=("vsa_torso", "--allow-other-robot"), outputs=("p.json",)),
    Probe("fit-validate-other-robot", _fit("{tmp}/rec.mcap", "--validate", "{tmp}/other.mcap"),
          _then(_copy("rec.mcap"), _with_metadata("other.mcap", robot="vsa_torso")),
          stderr_has=("other.mcap", "--allow-other-robot"), outputs=("p.json",), slow=True),
    Probe("fit-other-motors", _fit("{tmp}/m.mcap"), _with_metadata(
        "m.mcap", motors={"r_joint1": {"gear_ratio": 160.0, "torque_constant_NmA": 0.0369}}),
          stderr_has=("r_joint1", "gear ratio", "--allow-other-robot"), outputs=("p.json",), slow=True),
    Probe("fit-same-file-twice", _fit("{tmp}/rec.mcap", "{tmp}/rec.mcap"), _copy("rec.mcap"),
          stderr_has=("given twice",), outputs=("p.json",), slow=True),
    Probe("fit-copy-twice", _fit("{tmp}/rec.mcap", "{tmp}/copy.mcap"),
          _then(_copy("rec.mcap"), _copy("rec.mcap", rename={"rec.mcap": "copy.mcap"})),
          stderr_has=("same bytes",), outputs=("p.json",), slow=True),
    Probe("fit-validate-is-training", _fit("{tmp}/rec.mcap", "--validate", "{tmp}/rec.mcap"), _copy("rec.mcap"),
          stderr_has=("--validate", "also a training file"), outputs=("p.json",)),
    Probe("record-tau-ext-step", ("record", ROBOT, "{tmp}/short.csv", "-o", "{tmp}/r.mcap", "--tau-ext",
                                  "step:r_joint1:50:1"),
          _copy("short.csv", "short.json"), exit_code=3, stderr_has=("r_joint1", "outside", "r.mcap"),
          outputs=("r.mcap",), slow=True),
    Probe("record-payload-50", ("record", ROBOT, "{tmp}/short.csv", "-o", "{tmp}/r.mcap", "--payload", "50@r_link4"),
          _copy("short.csv", "short.json"), exit_code=3, stderr_has=("outside",), outputs=("r.mcap",), slow=True),
    Probe("record-bandwidth-tiny", ("record", ROBOT, "{tmp}/short.csv", "-o", "{tmp}/r.mcap", "--bandwidth",
                                    "1e-300"),
          _copy("short.csv", "short.json"), exit_code=3, stderr_has=("outside",), outputs=("r.mcap",), slow=True),
    # --- URDF inertials urdfdom would drop, mimic joints ---
    Probe("urdf-mass-nan", ("check", "{tmp}/arm.urdf"), _nonfinite_urdf('<mass value="', '<mass value="nan" x="'),
          stderr_has=("'l1'", "mass", "nan")),
    Probe("urdf-mass-inf-excite", ("excite", "{tmp}/arm.urdf", "-o", "{tmp}/t.csv", "--preset", "random"),
          _nonfinite_urdf('<mass value="', '<mass value="inf" x="'), stderr_has=("'l1'", "mass", "inf"),
          outputs=("t.csv",), slow=True),
    Probe("urdf-ixx-nan", ("excite", "{tmp}/arm.urdf", "-o", "{tmp}/t.csv", "--preset", "random"),
          _nonfinite_urdf('ixx="', 'ixx="nan" x="'), stderr_has=("'l1'", "ixx", "nan"), outputs=("t.csv",), slow=True),
    Probe("urdf-mimic-in-joints", ("excite", "{tmp}/arm.urdf", "-o", "{tmp}/t.csv", "--preset", "random",
                                   "--joints", "j1,j3"),
          _mimic_urdf, stderr_has=("j3", "mimics j2"), outputs=("t.csv",)),
    # --- rates, hashes, reports ---
    Probe("import-time-unit-us", ("import", "{tmp}/s.csv", "--robot", ROBOT, "-o", "{tmp}/d.mcap", "--time-col",
                                  "stamp", "--time-unit", "us", "--angle-unit", "deg", "--position", "{joint}_pos",
                                  "--current", "{joint}_cur", "--current-unit", "mA"),
          _seconds_log, stderr_has=("1e+08 Hz", "--time-unit"), outputs=("d.mcap",), slow=True),
    Probe("report-corrupt-params", ("report", "{tmp}", "-o", "{tmp}/r.html"),
          _then(_copy("rec.mcap"), _write("params.json", '{"schema": "sysid.params/1", "robot": "ev')),
          stderr_has=("params.json",), outputs=("r.html",)),
    # --- cosmetic ---
    Probe("joints-comma", ("excite", ROBOT, "-o", "{tmp}/t.csv", "--joints", ","), stderr_has=("--joints", "no joint"),
          outputs=("t.csv",)),
    Probe("joints-empty", ("excite", ROBOT, "-o", "{tmp}/t.csv", "--joints", ""), stderr_has=("--joints", "no joint"),
          outputs=("t.csv",), slow=True),
    Probe("motors-out-without-drive-gains", _fit("{tmp}/rec.mcap", "--motors-out", "{tmp}/m.yaml"),
          _copy("rec.mcap"), stderr_has=("--motors-out", "--drive-gains"), outputs=("p.json", "m.yaml")),
    Probe("number-300-digits", ("record", ROBOT, "{tmp}/short.csv", "-o", "{tmp}/r.mcap", "--substeps", N300),
          _copy("short.csv", "short.json"), stderr_has=("301 digits",), outputs=("r.mcap",), check=_short_line,
          slow=True),
    Probe("yaml-12-float", ("excite", ROBOT, "-o", "{tmp}/t.csv", "--periods", "1", "--motors", "{tmp}/m.yaml"),
          _motors_yaml, exit_code=0, outputs=("t.csv", "t.json"), slow=True),  # YAML 1.1 reads 2e-5 as a string
    Probe("prior-1e300", _fit("{tmp}/rec.mcap", "--prior", "1e300"), _copy("rec.mcap"), stderr_has=("--prior",),
          outputs=("p.json",)),
    # --- issue 24: current beyond the motors file's limit (mA read as A) ---
    Probe("import-ma-as-a", ("import", "{tmp}/log.csv", "--robot", ROBOT, "-o", "{tmp}/d.mcap", *CSV_FLAGS),
          _copy("log.csv"), stderr_has=("'l_joint1_cur'", "mA", "8.18 A"), outputs=("d.mcap",),
          unchanged=("log.csv",)),
    Probe("fit-csv-ma-as-a", _fit("{tmp}/log.csv", *CSV_FLAGS), _copy("log.csv"),
          stderr_has=("'l_joint1_cur'", "--current-unit mA"), outputs=("p.json",), slow=True),
]

