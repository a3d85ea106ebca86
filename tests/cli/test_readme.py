"""README and docs figures and defaults against the code (ε 0.01 vs 0.05, a link outside the repo,
an option that does not exist): the README and every page of docs/ are checked alike."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
README = (ROOT / "README.md").read_text(encoding="utf-8")
#: Every Markdown file users read: the README and the docs site's pages, by path.
TEXTS = {"README.md": README, **{p.relative_to(ROOT).as_posix(): p.read_text(encoding="utf-8")
                                 for p in sorted((ROOT / "docs").rglob("*.md"))}}
ALL = "\n".join(TEXTS.values())
#: The written text (the CLI reference page is generated from the app, its wrapped help lines aside).
PROSE = "\n".join(text for name, text in TEXTS.items() if name != "docs/reference/cli.md")


def _click_commands() -> dict:
    import typer

    from sysid_cli.app import app

    group = typer.main.get_command(app)
    return dict(group.commands)


def test_coulomb_eps_is_the_code_default():
    from sysid.regressor import DEFAULT_COULOMB_EPS

    stated = {float(v) for v in re.findall(r"ε = ([0-9.]+) rad/s", ALL)}
    assert stated == {DEFAULT_COULOMB_EPS}


@pytest.mark.parametrize("name", sorted(TEXTS))
def test_links_resolve_inside_the_repository(name):
    """A relative link of the README resolves from the root, one of a docs page from its folder."""
    for target in re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", TEXTS[name]):
        if re.match(r"[a-z]+://", target):
            continue
        path = ((ROOT / name).parent / target).resolve()
        assert path.is_relative_to(ROOT) and path.exists(), (name, target)


def test_every_command_and_option_named_exists():
    commands = _click_commands()
    for name in set(re.findall(r"`sysid ([a-z]+)", ALL)):
        assert name in commands, name
    # get_params: `sysid scenario` adds the registry's scenario flags when it parses (sysid_cli.scenario_command)
    options = {opt for name, cmd in commands.items() for p in cmd.get_params(cmd.make_context(name, ["--help"],
                                                                                            resilient_parsing=True))
               for opt in p.opts + p.secondary_opts}
    options |= {"--version", "--help"}
    pytest_flags = {"-m", "-q", "-s", "-x"}
    named = set(re.findall(r"(?<![\w-])(--[a-z][a-z0-9-]+)", PROSE)) - pytest_flags
    missing = sorted(o for o in named if o not in options and not o.startswith("--hypothesis"))
    assert not missing, missing


@pytest.mark.parametrize("pattern, value", [
    (r"`--time-limit` \((\d+) s\) is a safety cut", "excite:time_limit"),
    (r"`--max-iter` iterations \((\d+)\)", "optimizer:max_iter"),
    (r"`--max-iter` (\d+) iterations", "demo:max_iter"),
    (r"`--time-limit`, (\d+) s, is only a safety cut", "demo:time_limit"),
    (r"condition number above 10⁴", "kappa"),
    (r"a joint moving less than ([0-9.]+)°", "range"),
    (r"`--duration` outside ([0-9.]+)–(\d+) s — (\d+) s for the handshake", "duration"),
])
def test_figures_and_defaults_match_the_code(pattern, value):
    from sysid.excitation.excite import MAX_CONDITION_NUMBER, MIN_RANGE_DEG
    from sysid.excitation.optimize import OptimizationOptions
    from sysid.pipeline.demo import DemoSpec
    from sysid.scenarios import MAX_DURATION_S, get_scenario

    match = re.search(pattern, ALL)
    assert match, pattern
    got = [float(g) for g in match.groups()]
    commands = _click_commands()

    def default(command: str, option: str) -> float:
        return float(next(p.default for p in commands[command].params if p.name == option))

    expected = {
        "excite:time_limit": [default("excite", "time_limit")],
        "optimizer:max_iter": [OptimizationOptions().max_iter],
        "demo:max_iter": [DemoSpec().max_iter, default("demo", "max_iter")][:1],
        "demo:time_limit": [DemoSpec().time_limit_s],
        "kappa": [],
        "range": [MIN_RANGE_DEG],
        "duration": [get_scenario("alpha").min_duration_s, MAX_DURATION_S, get_scenario("handshake").min_duration_s],
    }[value]
    assert got == expected
    if value == "kappa":
        assert MAX_CONDITION_NUMBER == 1e4
    if value.startswith("demo"):
        assert default("demo", value.split(":")[1]) == expected[0]
