"""No bundled robot's name, joint or frame name as a string literal in sysid/ or cli/ outside sysid/model/.

What a stage needs to know about a robot (default joints, which joints play the paper's, the
arms a scenario uses, DH tables, the demo robot) is on its registry entry
(:mod:`sysid.model.bundled`, asked through :mod:`sysid.model.registry`). A literal such as
``"r_joint4"`` or ``robot.name != "ever6"`` in a stage is knowledge the next robot cannot get
without an edit there, so this test fails with the file:line of every such literal.

Scanned: every string constant of the Python syntax tree, the pieces of f-strings included
(help texts and error messages count: an example naming a bundled joint is robot knowledge in
a message). Allowed: docstrings (module, class and function) and comments — they document
where a figure was measured ("measured on ever6") or what a default is, and steer nothing; a
comment is not in the syntax tree at all. Names are matched as whole identifiers, so
``joint4`` (the paper's per-arm numbering, keys of the admittance tables) or ``ever6_like``
would not match ``ever6``/``r_joint4``.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

from sysid.model.bundled import BUNDLED

ROOT = Path(__file__).resolve().parents[1]
SCANNED = ("sysid", "cli")
EXEMPT = ROOT / "sysid" / "model"


def _robot_words() -> set[str]:
    """Every bundled robot's name, its movable joints and the frames its entry names."""
    words: set[str] = set()
    for name, entry in BUNDLED.items():
        words.add(name)
        words.update(entry.load(()).movable)
        for arm in entry.paper_arms.values():
            words.update(arm.joints.values())
            words.update(f for f in (arm.hand, *arm.contact_frames, *arm.drawn_frames) if f)
    return words


def _docstrings(tree: ast.AST) -> set[int]:
    kinds = (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)
    return {id(node.body[0].value) for node in ast.walk(tree)
            if isinstance(node, kinds) and node.body and isinstance(node.body[0], ast.Expr)
            and isinstance(node.body[0].value, ast.Constant)}


def literal_hits(source: str, words: set[str]) -> list[tuple[int, str]]:
    """(line, literal) of every non-docstring string constant of ``source`` holding one of ``words``."""
    pattern = re.compile(r"(?<![A-Za-z0-9_])(" + "|".join(map(re.escape, sorted(words))) + r")(?![A-Za-z0-9_])")
    tree = ast.parse(source)
    docs = _docstrings(tree)
    return sorted((node.lineno, node.value) for node in ast.walk(tree)
                  if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docs
                  and pattern.search(node.value))


def test_the_scanner_flags_literals_and_spares_docstrings():
    source = '"""Measured on ever6."""\n\ndef f(robot):\n    """Also ever6."""\n    # a comment: ever6\n' \
             '    if robot.name != "ever6":\n        return f"{robot}: e.g. r_joint4=30"\n    return "ever6_like"\n'
    assert literal_hits(source, {"ever6", "r_joint4"}) == [(6, "ever6"), (7, ": e.g. r_joint4=30")]


def test_the_words_cover_every_bundled_robot():
    words = _robot_words()
    assert set(BUNDLED) <= words and len(words) > 2 * len(BUNDLED)  # names plus their joints
    assert all(any(w.startswith(p) for w in words) for p in ("l_joint", "r_joint"))


@pytest.mark.parametrize("top", SCANNED)
def test_no_robot_name_outside_sysid_model(top):
    words = _robot_words()
    found = []
    for path in sorted((ROOT / top).rglob("*.py")):
        if EXEMPT in path.parents:
            continue
        for line, text in literal_hits(path.read_text(encoding="utf-8"), words):
            found.append(f"{path.relative_to(ROOT)}:{line}: {text[:70]!r}")
    assert not found, ("robot names as literals (put the knowledge on the registry entry, sysid/model/bundled.py):\n"
                       + "\n".join(found))
