"""Hostile-input probes of issue 29's process, bounded-input, traceback, XML and path findings.

Each probe carries the finding's exact input; big inputs are made cheaply (a sparse file via
``truncate``, a gzip bomb generated here, a FIFO via ``os.mkfifo``) and the limits are lowered
through their documented overrides (``SYSID_MAX_INPUT_BYTES``, ``SYSID_MEMORY_BUDGET_BYTES``),
so nothing allocates gigabytes. Run by ``tests/fuzz/test_hostile.py``.
"""

from __future__ import annotations

import gzip
import json
import os
from pathlib import Path

from tests.fuzz.probe import Probe

__all__ = ["PROBES"]

_J = "<joint"
_INERTIAL = ('<inertial><mass value="{mass}"/><origin xyz="0 0 0.1"/><inertia ixx="0.01" ixy="0" ixz="0" '
             'iyy="0.01" iyz="0" izz="0.01"/></inertial>')
_JOINT = ('<joint name="j{k}" type="revolute"><parent link="l{p}"/><child link="l{k}"/><origin xyz="0 0 0.1"/>'
          '<axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="10" velocity="1"/></joint>')


def _urdf(n: int = 1, mass: str = "1", doctype: str = "", name: str = "r") -> str:
    body = ['<?xml version="1.0"?>', doctype, f'<robot name="{name}">', '<link name="l0"/>']
    for k in range(1, n + 1):
        body += [f'<link name="l{k}">{_INERTIAL.format(mass=mass)}</link>', _JOINT.format(k=k, p=k - 1)]
    return "\n".join([*body, "</robot>"]) + "\n"


_LAUGHS = "<!DOCTYPE lolz [\n <!ENTITY lol \"lol\">\n" + "".join(
    f' <!ENTITY lol{k} "{("&lol" + (str(k - 1) if k > 2 else "") + ";") * 10}">\n' for k in range(2, 9)) + "]>"
_XXE = '<!DOCTYPE r [\n <!ENTITY xxe SYSTEM "file:///etc/passwd">\n]>'


def _write(name: str, text: str | bytes):
    def setup(folder: Path) -> None:
        path = folder / name
        path.write_bytes(text if isinstance(text, bytes) else text.encode())
    return setup


def _log_csv(folder: Path, name: str = "log.csv", seconds: float = 4.0) -> Path:
    """A plausible 100 Hz CSV log of ever6 (position, velocity, current per joint)."""
    import numpy as np

    from sysid.model import load_robot

    robot = load_robot("ever6")
    t = np.arange(0.0, seconds, 0.01)
    cols, rows = ["t"], [t]
    for k, joint in enumerate(robot.joints):
        w = 2 * np.pi * (0.2 + 0.05 * k)
        cols += [f"{joint}.q", f"{joint}.dq", f"{joint}.i"]
        rows += [0.3 * np.sin(w * t), 0.3 * w * np.cos(w * t), 0.5 * np.sin(w * t + 1)]
    path = folder / name
    np.savetxt(path, np.column_stack(rows), delimiter=",", header=",".join(cols), comments="", fmt="%.9g")
    return path


def _dataset(folder: Path, name: str = "train.mcap") -> Path:
    from sysid.dataset import write_dataset
    from sysid.model import load_robot
    from sysid.regressor import Regressor

    from tests.helpers import consistent_truth, synthetic_dataset

    robot = load_robot("ever6")
    path = folder / name
    write_dataset(synthetic_dataset(robot, consistent_truth(Regressor(robot), seed=3), seconds=6.0, seed=4), path)
    return path


def _symlink_loop(folder: Path) -> None:
    os.symlink("loop.csv", folder / "loop.csv")


def _fifo(folder: Path) -> None:
    os.mkfifo(folder / "fifo.csv")  # no writer: opening it for reading would block forever


def _sparse(folder: Path) -> None:
    with open(folder / "sparse.csv", "wb") as stream:  # the probe's 2 GB sparse file, no disk used
        stream.truncate(2 * 1024**3)


def _gz_bomb(folder: Path) -> None:
    with gzip.open(folder / "bomb.csv.gz", "wb", compresslevel=9) as stream:  # 30 kB inflating to 30 MB
        stream.write(b"t,a\n")
        for _ in range(30):
            stream.write(b"0" * (1 << 20))


def _nul_csv(megabytes: int):
    def setup(folder: Path) -> None:
        with open(folder / "nul.csv", "wb") as stream:  # NUL bytes, one "line" (the probe's: 50 MB)
            stream.truncate(megabytes * 1024**2)
    return setup


def _evil_bag(paths: list[str]):
    def setup(folder: Path) -> None:
        bag = folder / "bag"
        bag.mkdir()
        (bag / "metadata.yaml").write_text("rosbag2_bagfile_information:\n  storage_identifier: mcap\n"
                                           f"  relative_file_paths: {json.dumps(paths)}\n")
    return setup


def _params(folder: Path, mutate) -> None:
    """A params.json of a real (quick) fit, changed by ``mutate(content)``."""
    from sysid_cli.app import main

    _dataset(folder)
    assert main(["fit", "ever6", str(folder / "train.mcap"), "-o", str(folder / "fit.json"), "--cutoff", "10",
                 "--prior", "0"]) == 0
    content = json.loads((folder / "fit.json").read_text())
    mutate(content)
    (folder / "params.json").write_text(json.dumps(content))


def _xxe_urdf(content: dict) -> None:
    content["robot_urdf"] = content["robot_urdf"].replace("<robot ", _XXE + "\n<robot x=\"&xxe;\" ", 1)


def _path_urdf(content: dict) -> None:
    content["robot_urdf"] = "/etc/passwd"


def _mass(value):
    def mutate(content: dict) -> None:
        next(p for p in content["parameters"] if p["name"].endswith(".m"))["value"] = value
    return mutate


def _no_passwd(folder: Path) -> None:
    for path in folder.rglob("*"):
        if path.is_file() and path.stat().st_size < 1 << 20:
            assert b"root:x:0" not in path.read_bytes(), f"{path} holds another file's bytes"


def _traj(folder: Path) -> None:
    (folder / "t.csv").write_text("t\n0\n")  # never read: the flag is refused first


def _rest(seconds: float):
    """A trajectory of ever6 holding still for ``seconds`` (valid: inside the limits, at rest)."""
    def setup(folder: Path) -> None:
        import numpy as np

        from sysid.model import load_robot

        robot = load_robot("ever6")
        t = np.arange(0.0, seconds, 0.01)
        q0 = {"l_joint1": 0.1745, "l_joint2": 0.6981, "l_joint4": 0.6981, "r_joint1": 0.1745, "r_joint2": 0.6981,
              "r_joint4": 0.6981}
        cols, rows = ["t"], [t]
        for joint in robot.joints:
            cols += [f"{joint}.q", f"{joint}.dq", f"{joint}.ddq"]
            rows += [np.full_like(t, q0[joint]), 0 * t, 0 * t]
        np.savetxt(folder / "rest.csv", np.column_stack(rows), delimiter=",", header=",".join(cols), comments="",
                   fmt="%.17g")
    return setup


def _partial_kept(folder: Path) -> None:
    from sysid.dataset import read_dataset

    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a .partial is read as recovered
        assert read_dataset(folder / "o.mcap.partial").n_samples >= 100  # the samples before the divergence


def _nothing_left(folder: Path) -> None:
    assert sorted(p.name for p in folder.iterdir()) == ["rest.csv"], sorted(p.name for p in folder.iterdir())


def _cluster_capped(folder: Path) -> None:
    from sysid.threads import usable_cores

    accumulation = json.loads((folder / "p.json").read_text())["fit"]["accumulation"]
    assert accumulation["backend"] == "dask" and accumulation["threads"] <= usable_cores(), accumulation


_LOG = ("--robot", "ever6")
PROBES: list[Probe] = [
    # Hang: a FIFO without a writer, a pipe (process substitution), devices
    Probe("fifo_import", ("import", "{tmp}/fifo.csv", "-o", "{tmp}/o.mcap", *_LOG), _fifo,
          stderr_has=("pipe or FIFO", "regular file"), outputs=("o.mcap",)),
    Probe("fifo_fit", ("fit", "ever6", "{tmp}/fifo.csv", "-o", "{tmp}/p.json"), _fifo,
          stderr_has=("pipe or FIFO",), outputs=("p.json",)),
    Probe("dev_zero_import", ("import", "/dev/zero", "-o", "{tmp}/o.mcap", *_LOG), stderr_has=("device",),
          outputs=("o.mcap",)),
    Probe("dev_urandom_fit", ("fit", "ever6", "/dev/urandom", "-o", "{tmp}/p.json"), stderr_has=("device",),
          outputs=("p.json",)),
    Probe("dev_zero_urdf", ("inspect", "/dev/zero"), stderr_has=("device",)),
    Probe("dev_zero_trajectory", ("record", "ever6", "/dev/zero", "-o", "{tmp}/r.mcap"), stderr_has=("device",),
          outputs=("r.mcap", "r.mcap.partial")),
    Probe("dev_zero_columns", ("import", "{tmp}/log.csv", "-o", "{tmp}/o.mcap", *_LOG, "--columns", "/dev/zero"),
          _log_csv, stderr_has=("--columns", "device"), outputs=("o.mcap",)),
    Probe("fifo_mapping", ("import", "{tmp}/log.csv", "-o", "{tmp}/o.mcap", *_LOG, "--mapping", "{tmp}/fifo.csv"),
          lambda f: (_log_csv(f), _fifo(f)), stderr_has=("--mapping", "pipe or FIFO"), outputs=("o.mcap",)),
    Probe("dev_zero_tau_ext", ("record", "ever6", "{tmp}/rest.csv", "-o", "{tmp}/r.mcap", "--tau-ext", "/dev/zero"),
          _rest(0.5), stderr_has=("--tau-ext", "device"), outputs=("r.mcap", "r.mcap.partial")),
    Probe("dev_zero_environment", ("excite", "ever6", "-o", "{tmp}/x.csv", "--environment", "/dev/zero"),
          stderr_has=("device",), outputs=("x.csv", "x.json")),
    # Hang: --workers 1000 on a local Dask cluster started ~1000 workers; capped at the usable cores
    Probe("dask_local_workers_1000", ("fit", "ever6", "{tmp}/train.mcap", "-o", "{tmp}/p.json", "--scheduler",
                                      "local", "--workers", "1000", "--cutoff", "10", "--prior", "0"), _dataset,
          exit_code=0, outputs=("p.json",), check=_cluster_capped, slow=True),
    # Tracebacks: symlink loop, sparse, gzip bomb, NUL bytes
    Probe("symlink_loop_import", ("import", "{tmp}/loop.csv", "-o", "{tmp}/o.mcap", *_LOG), _symlink_loop,
          stderr_has=("loop",), outputs=("o.mcap",)),
    Probe("symlink_loop_output", ("import", "{tmp}/log.csv", "-o", "{tmp}/loop.csv", *_LOG),
          lambda f: (_log_csv(f), _symlink_loop(f)), stderr_has=("loop",), unchanged=("log.csv",)),
    Probe("sparse_2gb_csv", ("import", "{tmp}/sparse.csv", "-o", "{tmp}/o.mcap", *_LOG), _sparse,
          stderr_has=("input limit", "SYSID_MAX_INPUT_BYTES"), outputs=("o.mcap",)),
    Probe("gz_bomb_csv", ("import", "{tmp}/bomb.csv.gz", "-o", "{tmp}/o.mcap", *_LOG), _gz_bomb,
          stderr_has=("inflates to more than",), outputs=("o.mcap",), extra={"env": {"SYSID_MAX_INPUT_BYTES": "1e7"}}),
    Probe("nul_5mb_csv", ("import", "{tmp}/nul.csv", "-o", "{tmp}/o.mcap", *_LOG), _nul_csv(5),
          outputs=("o.mcap",), extra={"max_stderr": 400}),
    Probe("nul_50mb_csv", ("import", "{tmp}/nul.csv", "-o", "{tmp}/o.mcap", *_LOG), _nul_csv(50),
          outputs=("o.mcap",), extra={"max_stderr": 400}, slow=True),
    # bounded resampling
    Probe("import_rate_1e6", ("import", "{tmp}/log.csv", "-o", "{tmp}/o.mcap", *_LOG, "--rate", "1e6"), _log_csv,
          stderr_has=("own rate 100 Hz", "at most"), outputs=("o.mcap",)),
    Probe("import_rate_1e-300", ("import", "{tmp}/log.csv", "-o", "{tmp}/o.mcap", *_LOG, "--rate", "1e-300"),
          _log_csv, stderr_has=("--rate",), outputs=("o.mcap",)),
    Probe("import_memory_budget", ("import", "{tmp}/log.csv", "-o", "{tmp}/o.mcap", *_LOG, "--rate", "1000"),
          _log_csv, stderr_has=("memory budget", "SYSID_MEMORY_BUDGET_BYTES"), outputs=("o.mcap",),
          extra={"env": {"SYSID_MEMORY_BUDGET_BYTES": "1e5"}}),
    # numeric flags that overflowed
    Probe("record_current_noise_1e300", ("record", "ever6", "{tmp}/t.csv", "-o", "{tmp}/r.mcap", "--current-noise",
                                         "1e300"), _traj, stderr_has=("current_noise",), outputs=("r.mcap",)),
    Probe("record_current_resolution_1e300", ("record", "ever6", "{tmp}/t.csv", "-o", "{tmp}/r.mcap",
                                              "--current-resolution", "1e300"), _traj,
          stderr_has=("current_resolution",), outputs=("r.mcap",)),
    Probe("fit_cutoff_1e-300", ("fit", "ever6", "{tmp}/train.mcap", "-o", "{tmp}/p.json", "--cutoff", "1e-300"),
          _dataset, stderr_has=("cut-off",), outputs=("p.json",)),
    Probe("fit_decimate_huge", ("fit", "ever6", "{tmp}/train.mcap", "-o", "{tmp}/p.json", "--decimate",
                                "99999999999999999999"), _dataset, stderr_has=("decimation",), outputs=("p.json",)),
    Probe("fit_decimate_100000", ("fit", "ever6", "{tmp}/train.mcap", "-o", "{tmp}/p.json", "--decimate", "100000"),
          _dataset, stderr_has=("decimation",), outputs=("p.json",)),
    # left behind: a diverging simulation says what it kept, and keeps nothing empty
    Probe("record_diverges_at_once", ("record", "ever6", "{tmp}/rest.csv", "-o", "{tmp}/o.mcap", "--tau-ext",
                                      "step:r_joint1:1e300:0.2"), _rest(0.5),
          stderr_has=("diverged", "nothing was written"), outputs=("o.mcap", "o.mcap.partial"), check=_nothing_left),
    Probe("record_diverges_later", ("record", "ever6", "{tmp}/rest.csv", "-o", "{tmp}/o.mcap", "--tau-ext",
                                    "step:r_joint1:1e300:1"), _rest(2.0),
          stderr_has=("diverged", "o.mcap.partial", "sysid recover"), outputs=("o.mcap",), check=_partial_kept,
          slow=True, extra={"kept": ("o.mcap.partial",)}),
    # XML: billion laughs, XXE, a 1000-link chain, NaN masses
    Probe("billion_laughs_urdf", ("inspect", "{tmp}/laughs.urdf"), _write("laughs.urdf", _urdf(doctype=_LAUGHS,
                                                                                            name="&lol8;")),
          stderr_has=("entities",)),
    Probe("billion_laughs_excite", ("excite", "{tmp}/laughs.urdf", "-o", "{tmp}/x.csv"),
          _write("laughs.urdf", _urdf(doctype=_LAUGHS, name="&lol8;")), stderr_has=("entities",), outputs=("x.csv",)),
    Probe("xxe_urdf_check", ("check", "{tmp}/xxe.urdf"), _write("xxe.urdf", _urdf(doctype=_XXE, name="&xxe;")),
          stderr_has=("entities",)),
    Probe("xxe_urdf_excite", ("excite", "{tmp}/xxe.urdf", "-o", "{tmp}/x.csv"),
          _write("xxe.urdf", _urdf(doctype=_XXE, name="&xxe;")), stderr_has=("entities",), outputs=("x.csv",),
          check=_no_passwd),
    Probe("chain_1000_links", ("excite", "{tmp}/chain.urdf", "-o", "{tmp}/x.csv"), _write("chain.urdf", _urdf(1000)),
          stderr_has=("1,000 joints",), outputs=("x.csv",)),
    Probe("nanmass_urdf_check", ("check", "{tmp}/nanmass.urdf"), _write("nanmass.urdf", _urdf(mass="nan")),
          stderr_has=("l1", "mass", "nan")),  # the link, the field and the value
    Probe("params_xxe_export", ("export", "{tmp}/params.json", "--format", "urdf", "-o", "{tmp}/e.urdf"),
          lambda f: _params(f, _xxe_urdf), stderr_has=("entities",), outputs=("e.urdf",), check=_no_passwd,
          unchanged=("params.json",), slow=True),
    Probe("params_path_urdf_export", ("export", "{tmp}/params.json", "--format", "mjcf", "-o", "{tmp}/e.xml"),
          lambda f: _params(f, _path_urdf), stderr_has=("robot_urdf",), outputs=("e.xml",), check=_no_passwd,
          slow=True),
    Probe("params_nan_mass_export", ("export", "{tmp}/params.json", "--format", "urdf", "-o", "{tmp}/e.urdf"),
          lambda f: _params(f, _mass(float("nan"))), stderr_has=("mass",), outputs=("e.urdf",), slow=True),
    Probe("params_nan_mass_export_json", ("export", "{tmp}/params.json", "--format", "json", "-o", "{tmp}/e.json"),
          lambda f: _params(f, _mass(float("nan"))), stderr_has=("m", "nan"), outputs=("e.json",), slow=True),
    Probe("params_null_mass_export_yaml", ("export", "{tmp}/params.json", "--format", "yaml", "-o", "{tmp}/e.yaml"),
          lambda f: _params(f, _mass(None)), stderr_has=("finite",), outputs=("e.yaml",), slow=True),
    Probe("params_null_mass_export", ("export", "{tmp}/params.json", "--format", "mjcf", "-o", "{tmp}/e.xml"),
          lambda f: _params(f, _mass(None)), stderr_has=("mass",), outputs=("e.xml",), slow=True),
    # paths inside inputs stay inside them
    Probe("bag_lists_etc_passwd", ("import", "{tmp}/bag", "-o", "{tmp}/o.mcap", *_LOG, "--effort-unit", "A"),
          _evil_bag(["/etc/passwd"]), stderr_has=("outside the bag",), outputs=("o.mcap",), check=_no_passwd),
    Probe("bag_lists_dotdot", ("import", "{tmp}/bag", "-o", "{tmp}/o.mcap", *_LOG, "--effort-unit", "A"),
          _evil_bag(["../../../../../../etc/passwd"]), stderr_has=("outside the bag",), outputs=("o.mcap",)),
]
