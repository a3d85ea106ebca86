"""Every hostile input sysid has met, in one module: 0 tracebacks, 0 false successes, 0 leftovers.

The probes of ``tests/fuzz/probes_*.py`` (``probes_issue14.py``: the first hardening round's
table; ``probes_process.py``, ``probes_data.py``, ``probes_clearance.py``: the second's), then
the fuzz corpus, every failing input the fuzzing found, replayed under the same property:

``corpus/argv/*.json``: ``{"argv": [...], "found": "how it failed before the fix"}`` (optional
``"expect"``: the exit code, default 2; ``"slow": true`` for a case that runs a whole demo);
``corpus/mcap/*``: damaged files given to ``sysid recover`` and ``sysid fit``;
``corpus/files/<case>/``: inputs a command must never overwrite or misread (``case.json``:
``{"argv": [...], "found": ...}`` with ``{dir}`` standing for a copy of the folder; optional
``"expect"``, default 2), replayed on a copy: the inputs keep their bytes and nothing new appears
after a refusal.
``corpus/signals/*.json``: ``{"argv": [...], "signal": "SIGTERM", "after_s": 0.6}``, a fit stopped by
that signal with its output captured through pipes (slow: a subprocess each). Outputs go to a
temporary folder; inputs are read only.
"""

from __future__ import annotations

import hashlib
import importlib
import json
import warnings
from pathlib import Path

import pytest

from tests.fuzz.harness import CORPUS, check_cli, check_library, fresh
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


# --- the fuzz corpus ---------------------------------------------------------------------------------

ARGV = [pytest.param(p, marks=pytest.mark.slow) if json.loads(p.read_text()).get("slow") else p
        for p in sorted((CORPUS / "argv").glob("*.json"))]
MCAP = sorted((CORPUS / "mcap").glob("*.mcap"))
OUTPUT = {"scenario": "s.mcap", "excite": "t.csv", "fit": "p.json"}


@pytest.mark.parametrize("case", ARGV, ids=[(p.values[0] if hasattr(p, "values") else p).stem for p in ARGV])
def test_argv_corpus(tmp_path: Path, case: Path) -> None:
    spec = json.loads(case.read_text())
    argv = spec["argv"]
    outputs = []
    if argv[0] in OUTPUT:
        outputs = [tmp_path / OUTPUT[argv[0]]]
        argv = [*argv, "-o", str(outputs[0])]
    elif argv[0] == "demo":  # a folder of outputs: in the test's folder, never the working directory
        argv = [*argv, "-o", str(tmp_path / "demo")]
    result = check_cli("corpus", argv, outputs, goal_exit=argv[0] == "reach")
    assert result.rc == spec.get("expect", 2)  # most are bad inputs, refused in one line


@pytest.mark.parametrize("case", MCAP, ids=[p.name for p in MCAP])
def test_mcap_corpus(tmp_path: Path, case: Path) -> None:
    from sysid.dataset import iter_dataset_chunks

    folder = fresh(tmp_path / "out")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for argv, out in ((["recover", str(case)], folder / "r.mcap"), (["fit", "ever6", str(case)], folder / "p.json")):
            assert check_cli("corpus", [*argv, "-o", str(out)], [out]).rc == 2
        check_library("corpus", lambda: sum(b.n_samples for b in iter_dataset_chunks(case, 50)))


FILES = sorted(p.parent for p in (CORPUS / "files").glob("*/case.json"))


@pytest.mark.parametrize("case", FILES, ids=[p.name for p in FILES])
def test_files_corpus(tmp_path: Path, case: Path) -> None:
    import hashlib
    import shutil

    folder = shutil.copytree(case, tmp_path / case.name)
    spec = json.loads((folder / "case.json").read_text())
    before = {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in folder.iterdir()}
    argv = [a.replace("{dir}", str(folder)) for a in spec["argv"]]
    result = check_cli("corpus", argv)
    assert result.rc == spec.get("expect", 2), result.err
    after = {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in folder.iterdir()}
    assert after == before, "an input was modified, or a refused command wrote a file"
SIGNALS = sorted((CORPUS / "signals").glob("*.json"))


@pytest.fixture(scope="module")
def signal_logs(tmp_path_factory) -> Path:
    from tests.cli.test_signals import make_logs

    return make_logs(tmp_path_factory.mktemp("signal_corpus"))


@pytest.mark.slow
@pytest.mark.parametrize("case", SIGNALS, ids=[p.stem for p in SIGNALS])
def test_signal_corpus(signal_logs: Path, case: Path) -> None:
    import signal

    from tests.cli.test_signals import expect_stopped, stop_fit

    spec = json.loads(case.read_text())
    signum = getattr(signal, spec["signal"])
    rc, err = stop_fit(signal_logs, signum, float(spec["after_s"]), spec["argv"])  # no hang, nothing left
    expect_stopped(signum, rc, err)


def test_the_corpus_is_not_empty() -> None:
    assert len(ARGV) >= 5 and len(MCAP) >= 3 and len(FILES) >= 3
