"""`sysid check MODEL`: is a URDF or MJCF physical (per link inertia, per joint friction)?"""

from __future__ import annotations

import sys
from typing import Annotated

import typer

from sysid_cli.common import JsonOpt, print_json

__all__ = ["register"]


def check(
    model: Annotated[str, typer.Argument(help="URDF or MJCF file, or a bundled robot name.")],
    allow_implausible: Annotated[bool, typer.Option(
        "--allow-implausible", help="Pass an export whose link mass or inertia is more than 4x off its nominal "
                                    "(refused by default: a unit mistake in the fitted log).")] = False,
    json_out: JsonOpt = False,
) -> None:
    """Check every link's mass, COM, principal moments, triangle inequality and pseudo-inertia, and every joint's
    friction and armature; load the file in MuJoCo (and a URDF in pinocchio), meshes included; exit 2 when
    something is not physical or does not load."""
    from sysid.model.engine_load import load_everywhere
    from sysid.model.physical import check_model
    from sysid.model.plausibility import FACTOR, implausible_model

    result = check_model(model)
    implausible = implausible_model(model, result)
    loads = load_everywhere(model, result.format)
    if json_out:
        print_json({**result.to_dict(), "implausible": implausible, "loads": [load.to_dict() for load in loads]})
    else:
        typer.echo(f"{result.model} ({result.format}): {len(result.links)} links with mass, {len(result.joints)} joints")
        lw = max([4, *(len(c.link) for c in result.links)])
        jw = max([1, *(len(j.joint) for j in result.joints)])
        typer.echo(f"{'link':{lw}s} {'mass':>10s} {'com [m]':>30s} {'principal moments [kg m2]':>36s} {'triangle':>9s}"
                   f" {'min eig J':>10s}")
        for c in result.links:
            com = " ".join(f"{v:9.4f}" for v in c.com)
            moments = " ".join(f"{v:11.4g}" for v in c.principal_moments)
            flag = "" if c.physical else "  NOT PHYSICAL"
            typer.echo(f"{c.link:{lw}s} {c.mass:10.4g} {com:>30s} {moments:>36s} {c.triangle_margin:9.2g}"
                       f" {c.pseudo_inertia_eigenvalues[0]:10.3g}{flag}")
        for j in result.joints:
            arm = "not in format" if j.armature is None else f"{j.armature:.4g}"
            flag = "" if not j.problems else "  NOT PHYSICAL"
            typer.echo(f"joint {j.joint:{jw}s} damping {j.damping:.4g}  friction {j.friction:.4g}  armature {arm}{flag}")
        for load in loads:
            typer.echo(load.line())
        typer.echo(f"verdict: {_verdict(result, implausible, allow_implausible, loads)}: {len(result.links)} links "
                   f"and {len(result.joints)} joints checked")
    if not result.physical:  # the physical problem first: it is also why MuJoCo refuses such a file
        problems = result.problems
        more = f" (+{len(problems) - 3} more)" if len(problems) > 3 else ""
        sys.stderr.write(f"sysid: error: {result.model}: not physical: {'; '.join(problems[:3])}{more}; fix the "
                         "inertias or identify them (sysid fit --consistency lmi)\n")
        raise typer.Exit(2)
    if implausible and not allow_implausible:
        for line in implausible[1:]:
            sys.stderr.write(f"sysid: warning: implausible: {line}\n")
        sys.stderr.write(f"sysid: error: {result.model}: implausible against its nominal: {implausible[0]} (more "
                         f"than {FACTOR:g}x off: a unit mistake in the fitted log, mA as A, or a payload the URDF "
                         "lacks?); fit again, or pass --allow-implausible if the value is right\n")
        raise typer.Exit(2)
    for line in implausible:  # allowed: still said
        sys.stderr.write(f"sysid: warning: implausible: {line}\n")
    refused = [load for load in loads if not load.ok and not load.skipped]
    if refused:
        sys.stderr.write(f"sysid: error: {refused[0].line()}; fix the file (mesh paths are read from its folder)\n")
        raise typer.Exit(2)


def _verdict(result, implausible: list[str], allow_implausible: bool, loads) -> str:  # noqa: ANN001
    """The last line's verdict: every check named, the first failed one first."""
    if not result.physical:
        return f"NOT physical ({len(result.problems)} problem(s))"
    if implausible and not allow_implausible:
        return f"physical, but IMPLAUSIBLE against its nominal ({len(implausible)} link(s))"
    refused = [load.engine for load in loads if not load.ok and not load.skipped]
    if refused:
        return f"physical, but does NOT load in {', '.join(refused)}"
    engines = ", ".join(load.engine.split()[0] for load in loads if load.ok)
    skipped = ", ".join(load.engine.split()[0] for load in loads if load.skipped)
    plausible = " (implausible allowed)" if implausible else ""
    verdict = f"physical{plausible}, loads in {engines}" if engines else f"physical{plausible}"
    return verdict + (f", NOT loaded in {skipped} (see above)" if skipped else "")


def register(app: typer.Typer) -> None:
    """Add the check command."""
    app.command("check")(check)
