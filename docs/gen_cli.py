"""Generate the CLI reference page (``docs/reference/cli.md``) from the Typer app.

``python docs/gen_cli.py`` rewrites the page; ``python docs/gen_cli.py --check`` exits 1 when
the committed page differs from a fresh one (``tests/test_docs.py`` runs the same comparison),
so the reference cannot go stale. The text is each command's own ``--help`` at 100 columns.
"""

from __future__ import annotations

import sys
from pathlib import Path

PAGE = Path(__file__).resolve().parent / "reference" / "cli.md"
WIDTH = 100

__all__ = ["PAGE", "render", "main"]


def _help(command, name: str, parent) -> str:
    ctx = command.make_context(name, ["--help"], parent=parent, resilient_parsing=True,
                               terminal_width=WIDTH, max_content_width=WIDTH)
    return command.get_help(ctx).rstrip()


def render() -> str:
    """The page's Markdown: the root help, then one section per command in the app's order."""
    import typer

    from sysid_cli.app import app

    root = typer.main.get_command(app)
    root_ctx = root.make_context("sysid", ["--help"], resilient_parsing=True, terminal_width=WIDTH,
                                 max_content_width=WIDTH)
    parts = ["# CLI reference", "",
             "Generated from the Typer app by `python docs/gen_cli.py`; `tests/test_docs.py` fails when this page",
             "differs from a fresh one. `-h` and `--help` work on every command.", "",
             "```text", root.get_help(root_ctx).rstrip(), "```", ""]
    for name in root.list_commands(root_ctx):
        command = root.get_command(root_ctx, name)
        parts += [f"## sysid {name}", "", "```text", _help(command, name, root_ctx), "```", ""]
    return "\n".join(parts)


def main(argv: list[str]) -> int:
    """Write the page, or with ``--check`` compare it with a fresh one."""
    text = render()
    if "--check" in argv:
        if not PAGE.exists() or PAGE.read_text(encoding="utf-8") != text:
            sys.stderr.write(f"{PAGE} is stale: run python docs/gen_cli.py\n")
            return 1
        return 0
    PAGE.parent.mkdir(parents=True, exist_ok=True)
    PAGE.write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
