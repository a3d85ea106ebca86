"""Packaging: a non-editable install runs from any directory, bundled data included."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_every_subpackage_is_listed_in_pyproject():
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    on_disk = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "sysid").rglob("__init__.py")}
    assert on_disk <= listed, f"add {sorted(on_disk - listed)} to [tool.setuptools] packages"


def _build_isolation_flags() -> list[str]:
    """``--no-build-isolation`` when this environment's packages satisfy ``[build-system] requires``
    (the test extra installs its setuptools): the same backend then builds the same wheel without pip
    first installing setuptools into a fresh environment (~4 s of CPU, and an index query, per build).
    Otherwise pip's isolated build. ``pip install '.[test]'`` itself is an isolated non-editable build."""
    from importlib.metadata import PackageNotFoundError, version

    from packaging.requirements import Requirement

    for text in tomllib.loads((ROOT / "pyproject.toml").read_text())["build-system"]["requires"]:
        requirement = Requirement(text)
        try:
            if version(requirement.name) not in requirement.specifier:
                return []
        except PackageNotFoundError:
            return []
    return ["--no-build-isolation"]


def test_non_editable_install_runs_from_another_directory(tmp_path):
    target = tmp_path / "site"
    build = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", *_build_isolation_flags(), "--target",
         str(target), str(ROOT)],
        capture_output=True, text=True, timeout=600,
    )
    assert build.returncode == 0, build.stderr[-2000:]
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {**os.environ, "PYTHONPATH": str(target)}
    script = target / "bin" / "sysid"
    assert script.is_file()
    run = [sys.executable, str(script)]
    assert subprocess.run([*run, "--help"], cwd=elsewhere, env=env, capture_output=True).returncode == 0
    result = subprocess.run([*run, "inspect", "ever6", "--json"], cwd=elsewhere, env=env, capture_output=True,
                            text=True)
    assert result.returncode == 0, result.stderr
    info = json.loads(result.stdout)
    assert info["robot"] == "ever6" and info["n_base"] == 46
    # the code ran from the install, not from the source tree
    where = subprocess.run([sys.executable, "-c", "import sysid, sysid_data; print(sysid.__file__, sysid_data.__file__)"],
                           cwd=elsewhere, env=env, capture_output=True, text=True).stdout
    assert str(target) in where and str(ROOT) not in where
    # the real-data tutorial's files ship with it, the licence beside the logs
    real = target / "sysid_data" / "real" / "kinova_gen3"
    for name in ("RunTrajectory1.csv.gz", "Trajectory1.csv.gz", "gen3_7dof.urdf", "motors.yaml", "mapping.yaml",
                 "README.md", "LICENSE"):
        assert (real / name).is_file(), name
