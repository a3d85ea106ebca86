"""The scenario registry: every scenario the CLI, the demo and the report know, in report order.

Adding a scenario is one module declaring a :class:`~sysid.scenarios.spec.Scenario` and one
entry in :data:`_BUILTIN` (or :func:`register` at run time, e.g. in a notebook or a test).
``sysid scenario`` takes its NAME choices and its scenario flags from here, the demo runs each
scenario's ``demo_runs``, and the report gives each scenario its section.
"""

from __future__ import annotations

from sysid.errors import InputError
from sysid.scenarios import alpha, handshake, hug
from sysid.scenarios.spec import Scenario, ScenarioOption

__all__ = ["demo_runs", "figure_ids", "get_scenario", "register", "registered", "scenario_names", "scenario_options",
           "unregister"]

_BUILTIN: tuple[Scenario, ...] = (alpha.SCENARIO, handshake.SCENARIO, hug.SCENARIO)
_REGISTRY: dict[str, Scenario] = {s.name: s for s in _BUILTIN}


def registered() -> tuple[Scenario, ...]:
    """Every scenario, in registration order (the report's order)."""
    return tuple(_REGISTRY.values())


def scenario_names() -> tuple[str, ...]:
    """The registered names (the CLI's NAME choices)."""
    return tuple(_REGISTRY)


def get_scenario(name: str) -> Scenario:
    """The scenario called ``name``.

    Raises:
        InputError: no such scenario.
    """
    try:
        return _REGISTRY[name]
    except (KeyError, TypeError):
        raise InputError(f"unknown scenario {name!r}; choose one of {list(_REGISTRY)}") from None


def _check_options(candidate: Scenario, others: tuple[Scenario, ...]) -> None:
    for option in candidate.options:
        for other in others:
            for theirs in other.options:
                if theirs.name == option.name and theirs != option:
                    raise InputError(f"scenario {candidate.name}: option {option.flag} differs from scenario "
                                     f"{other.name}'s (one CLI flag serves both); declare it the same or rename it")


def register(scenario: Scenario, replace: bool = False) -> Scenario:
    """Add a scenario (at the end of the report's order).

    Raises:
        InputError: the name is taken (and not ``replace``), or an option shares a flag with
            another scenario's but differs from it.
    """
    if not isinstance(scenario, Scenario):
        raise InputError(f"register() takes a sysid.scenarios.Scenario, got {type(scenario).__name__}")
    if scenario.name in _REGISTRY and not replace:
        raise InputError(f"scenario {scenario.name!r} is already registered; pass replace=True or choose another name")
    _check_options(scenario, tuple(s for s in _REGISTRY.values() if s.name != scenario.name))
    _REGISTRY[scenario.name] = scenario
    return scenario


def unregister(name: str) -> Scenario:
    """Remove a scenario (a built-in one too); returns it.

    Raises:
        InputError: no such scenario.
    """
    scenario = get_scenario(name)
    del _REGISTRY[name]
    return scenario


def scenario_options() -> tuple[ScenarioOption, ...]:
    """Every scenario's options, each flag once, in registration order (the CLI's scenario flags)."""
    seen: dict[str, ScenarioOption] = {}
    for scenario in _REGISTRY.values():
        for option in scenario.options:
            seen.setdefault(option.name, option)
    return tuple(seen.values())


def demo_runs() -> tuple[tuple[str, str, dict], ...]:
    """(file stem, scenario name, options) of every run the demo makes: ``scenario_<key>``."""
    out = []
    for scenario in _REGISTRY.values():
        for options in scenario.demo_runs:
            out.append((f"scenario_{scenario.key_of({'name': scenario.name, **options})}", scenario.name,
                        dict(options)))
    return tuple(out)


def figure_ids() -> tuple[str, ...]:
    """The figures the scenarios' sections draw from the demo's runs, in page order."""
    return tuple(fid for scenario in _REGISTRY.values() for fid in scenario.figure_ids)
