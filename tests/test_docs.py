"""The docs site and the README stay true: generated pages current, sizes, no issue numbers,
every measured figure with its command and date, every error class documented, and (slow) the
strict mkdocs build."""

from __future__ import annotations

import importlib.util
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
README = (ROOT / "README.md").read_text(encoding="utf-8")
PAGES = {p.relative_to(DOCS).as_posix(): p.read_text(encoding="utf-8") for p in sorted(DOCS.rglob("*.md"))}
DATE = re.compile(r"\b20\d\d-\d\d-\d\d\b")


def _gen_cli():
    spec = importlib.util.spec_from_file_location("gen_cli", DOCS / "gen_cli.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_cli_reference_equals_a_fresh_one():
    """Regenerate with `python docs/gen_cli.py` after changing a command or an option."""
    assert PAGES["reference/cli.md"] == _gen_cli().render()


def test_readme_is_short_and_starts_with_what_and_how():
    assert len(README) <= 15000, len(README)
    head = "\n".join(README.splitlines()[:20])
    assert "motor current" in head and "pip install ." in head and "sysid demo" in head


@pytest.mark.parametrize("name", ["README.md", *PAGES])
def test_no_issue_numbers(name):
    text = README if name == "README.md" else PAGES[name]
    assert not re.search(r"\b[Ii]ssue\s+\d+|#\d{1,3}\b", text), name


def _table_rows(text: str, heading: str) -> list[list[str]]:
    """The body rows of every table under the Markdown heading ``heading`` (up to the next one of its level)."""
    level = heading.split(" ", 1)[0]
    section = text.split(heading + "\n", 1)[1]
    section = re.split(rf"\n{level} ", section, maxsplit=1)[0]
    rows = [line for line in section.splitlines() if line.startswith("|")]
    return [[c.strip() for c in r.strip("|").split("|")] for r in rows if not set(r) <= set("|-: ")
            and not r.startswith("| measure") and not r.startswith("| case") and not r.startswith("| run")
            and not r.startswith("| |")]


@pytest.mark.parametrize("heading", ["## Accuracy", "## Speed"])
def test_every_measured_figure_in_the_readme_has_its_command_and_date(heading):
    rows = _table_rows(README, heading)
    assert len(rows) >= 4
    for row in rows:
        assert DATE.fullmatch(row[-1]), row  # the date of the measurement
        assert "`" in row[-2] or "quickstart" in row[-2] or "tutorial" in row[-2], row  # its command


def test_every_measured_figure_on_the_accuracy_page_has_its_date():
    """Each table row carries its date, or the paragraph introducing the table does; so does every
    paragraph that says "Measured"."""
    blocks = re.split(r"\n\s*\n", PAGES["accuracy-speed.md"])
    for before, block in zip(["", *blocks], blocks):
        rows = [line for line in block.splitlines() if line.startswith("|")][2:]  # after header and rule
        if rows and not DATE.search(before):
            for row in rows:
                assert DATE.search(row), row
        if "Measured" in block:
            assert DATE.search(block), block[:80]


def test_readme_figures_agree_with_the_docs():
    """A figure the README quotes is the one the docs page gives (the README is a summary of them)."""
    page = PAGES["accuracy-speed.md"] + PAGES["getting-started.md"] + PAGES["tutorials/kinova.md"]
    for figure in ("0.0849 N·m", "0.0838 N·m", "3.652", "0.0220 N·m", "27.9 %", "3.49 N·m", "38.4 %", "184 MB",
                   "329×", "1.06 s", "1.83 ×", "1.26"):
        assert figure in README and figure in page, figure


def test_troubleshooting_lists_every_error_class():
    import sysid.errors as errors

    page = PAGES["troubleshooting.md"]
    for name in errors.__all__:
        assert f"`{name}`" in page, name


def test_quickstart_and_own_arm_are_the_same_in_readme_and_docs():
    def blocks(text: str) -> list[str]:
        return re.findall(r"```bash\n(.*?)```", text, flags=re.S)

    docs = blocks(PAGES["getting-started.md"])
    for block in blocks(README)[1:3]:  # quickstart, own arm
        assert block in docs, block[:60]


@pytest.mark.slow
@pytest.mark.skipif(importlib.util.find_spec("mkdocs") is None, reason="needs the docs extra: pip install '.[docs]'")
def test_mkdocs_build_strict(tmp_path):
    """The site builds with every warning an error (broken links and anchors included)."""
    run = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(tmp_path / "site")],
                         cwd=ROOT, capture_output=True, text=True, timeout=600,
                         env={**__import__("os").environ, "NO_MKDOCS_2_WARNING": "1"})
    assert run.returncode == 0, run.stderr[-3000:]
    assert (tmp_path / "site" / "index.html").is_file() and (tmp_path / "site" / "tutorials" / "kinova" / "index.html").is_file()
    shutil.rmtree(tmp_path / "site")


@pytest.mark.parametrize("name", sorted(n for n in PAGES if n != "reference/cli.md"))
def test_every_measured_paragraph_of_the_docs_has_its_date(name):
    """"Measured (...)" on any page says when (the commands are beside the figures)."""
    for paragraph in re.split(r"\n\s*\n", PAGES[name]):
        if re.search(r"\bMeasured \(", paragraph):
            assert DATE.search(paragraph), (name, paragraph[:100])
