"""The ``sysid scenario`` command's click class: NAME's choices and the scenario flags come from the registry.

The registry (:mod:`sysid.scenarios.registry`) is read when the command parses or shows its help,
not when the CLI starts, so ``sysid --help`` loads no library and a scenario registered at run
time (a notebook, a test) is a choice with its own flags. Each registered
:class:`sysid.scenarios.ScenarioOption` becomes one flag (``--alpha/--no-alpha``,
``--reference``, ``--target-width``); only the flags given on the command line reach the spec,
so a flag of another scenario is refused by name instead of ignored.
"""

from __future__ import annotations

from typing import Any

from typer.core import TyperCommand, TyperOption

__all__ = ["OPTIONS_KEY", "ScenarioCommand"]

#: Where the given scenario flags are left for the command (``ctx.meta``).
OPTIONS_KEY = "sysid.scenario_options"
_AFTER = "output"  # the scenario flags are listed after -o


def _click_option(option: Any) -> TyperOption:
    if option.kind == "bool":
        decls = [f"{option.flag}/--no-{option.flag[2:]}", option.name]
        return TyperOption(param_decls=decls, default=option.default, is_flag=True, help=option.help,
                           show_default=True)
    kind = float if option.kind == "float" else str
    return TyperOption(param_decls=[option.flag, option.name], type=kind, default=option.default, help=option.help,
                       show_default=True)


class ScenarioCommand(TyperCommand):
    """A Typer command whose scenario flags and NAME help are the registry's."""

    def _registry_params(self) -> list[Any]:
        from sysid.scenarios.registry import scenario_options

        return [_click_option(o) for o in scenario_options()]

    def get_params(self, ctx: Any) -> list[Any]:
        from sysid.scenarios.registry import scenario_names

        params = list(super().get_params(ctx))
        for param in params:
            if param.name == "name":
                param.help = f"The scenario: {', '.join(scenario_names())}."
        at = next((k + 1 for k, p in enumerate(params) if p.name == _AFTER), len(params))
        return params[:at] + self._registry_params() + params[at:]

    def format_epilog(self, ctx: Any, formatter: Any) -> None:
        from sysid.scenarios.registry import registered

        with formatter.section("Scenarios"):
            formatter.write_dl([(s.name, s.summary) for s in registered()])
        super().format_epilog(ctx, formatter)

    def invoke(self, ctx: Any) -> Any:
        from sysid.scenarios.registry import scenario_options

        names = {o.name for o in scenario_options()}
        given = {}
        for name in names & set(ctx.params):
            value = ctx.params.pop(name)
            if ctx.get_parameter_source(name).name != "DEFAULT":
                given[name] = value
        ctx.meta[OPTIONS_KEY] = given
        return super().invoke(ctx)
