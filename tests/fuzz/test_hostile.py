"""Every hostile-input probe of ``tests/fuzz/probes_*.py``: 0 tracebacks, 0 false successes, 0 leftovers."""

from __future__ import annotations

import hashlib
import importlib
from pathlib import Path

import pytest

from tests.fuzz.harness import check_cli
from tests.fuzz.probe import Probe

_HERE = Path(__file__).resolve().parent


def _all_probes() -> list[Probe]:
    probes: list[Probe] = []
    for module in sorted(_HERE.glob("probes_*.py")):
        probes.extend(importlib.import_module(f"tests.fuzz.{module.stem}").PROBES)
    names = [p.name for p in probes]
    assert len(names) == len(set(names)), "probe names must be unique"
    return probes


def _param(probe: Probe):
    return pytest.param(probe, id=probe.name, marks=[pytest.mark.slow] if probe.slow else [])


def _files(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*") if not p.is_dir() or p.is_symlink()}


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.parametrize("probe", [_param(p) for p in _all_probes()])
def test_probe(probe: Probe, tmp_path: Path, monkeypatch) -> None:
    for name, value in probe.extra.get("env", {}).items():  # a limit lowered through its documented override
        monkeypatch.setenv(name, value)
    folder = tmp_path / "probe"
    folder.mkdir()
    if probe.setup is not None:
        probe.setup(folder)
    monkeypatch.chdir(folder)  # whatever a command writes into its working directory is seen below
    made = _files(folder)
    before = {rel: _digest(folder / rel) for rel in probe.unchanged}
    argv = [a.replace("{tmp}", str(folder)) for a in probe.argv]
    outputs = [folder / rel for rel in probe.outputs]
    result = check_cli(f"hostile {probe.name}", argv, outputs=outputs if probe.exit_code != 2 or outputs else (),
                       goal_exit=probe.exit_code == 3)
    assert result.rc == probe.exit_code, f"exit {result.rc}, expected {probe.exit_code}: {result.err}"
    if "max_stderr" in probe.extra:  # an input echoed back is capped
        assert len(result.err) <= probe.extra["max_stderr"], f"{len(result.err)} characters of stderr"
    for text in probe.stderr_has:
        assert text.lower() in result.err.lower(), f"stderr lacks {text!r}: {result.err}"
    if probe.exit_code == 2:
        for path in outputs:
            assert not path.exists(), f"refused, yet {path.name} was written"
    for rel, digest in before.items():
        assert _digest(folder / rel) == digest, f"input {rel} was modified"
    if probe.exit_code == 2:  # refused: nothing new anywhere, but what the probe says is kept (and said)
        left = sorted(_files(folder) - made - set(probe.extra.get("kept", ())))
        assert not left, f"refused, yet left {left}"
    if probe.check is not None:
        probe.check(folder)
