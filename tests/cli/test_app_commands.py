"""The CLI builds only the command a run invokes; help and misspellings still see them all."""

from __future__ import annotations

from sysid_cli.app import _invoked, app, main


def test_a_run_builds_only_its_command():
    every = app.registered_commands
    names = [c.name or c.callback.__name__ for c in _invoked(every, ["fit", "ever6", "log.mcap", "--json"])]
    assert names == ["fit"]
    for argv in ([], ["--help"], ["--version"], ["fitt", "x"]):  # the help lists all; click suggests the nearest
        assert _invoked(every, argv) is every


def test_the_registry_is_whole_again_after_a_run(capsys):
    before = list(app.registered_commands)
    assert main(["models"]) == 0
    assert app.registered_commands == before and len(before) > 10
    assert main(["fitt"]) == 2 and "Did you mean 'fit'" in capsys.readouterr().err
