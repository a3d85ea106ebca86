"""`sysid models` and `sysid inspect`."""

from __future__ import annotations

from typing import Annotated

import typer

from sysid_cli.common import JointsOpt, JsonOpt, LockOpt, MotorsOpt, RobotArg, load_robot_from_cli, print_json

__all__ = ["register"]


def models(
    prepare: Annotated[list[str] | None, typer.Option(
        "--prepare", metavar="ROBOT",
        help="Build ROBOT's compiled regressor kernel now (bundled name or URDF; repeatable), so its first "
             "fit does not pay for it; with --joints, --lock and --friction as the fit will use them.")] = None,
    joints: JointsOpt = None,
    lock: LockOpt = None,
    friction: Annotated[str, typer.Option(help="Friction terms of the prepared kernel (as sysid fit's --friction).")
                        ] = "viscous,coulomb",
    json_out: JsonOpt = False,
) -> None:
    """List the bundled robots, or prepare robots' regressor kernels (--prepare)."""
    from sysid.model import BUNDLED

    if prepare:
        from sysid.regressor.kernel import prepare_robot_kernel

        done = [prepare_robot_kernel(load_robot_from_cli(name, None, joints, lock), friction) | {"robot": name}
                for name in prepare]
        if json_out:
            print_json({"prepared": done})
            return
        for row in done:
            typer.echo(f"{row['robot']}: {'already built' if row['cached'] else 'built'} in {row['seconds']} s "
                       f"({row['library']})")
        return
    if json_out:
        print_json({"robots": [{"name": e.name, "description": e.description} for e in BUNDLED.values()]})
        return
    for entry in BUNDLED.values():
        typer.echo(f"{entry.name:<12} {entry.description}")


def inspect(
    robot: RobotArg,
    motors: MotorsOpt = None,
    joints: JointsOpt = None,
    lock: LockOpt = None,
    friction: Annotated[
        str, typer.Option(help="Friction/motor terms per joint: comma list of viscous, coulomb, offset, armature, "
                               "stribeck, asymmetric.")
    ] = "viscous,coulomb",
    base: Annotated[bool, typer.Option("--base", help="List the base parameters as combinations.")] = False,
    json_out: JsonOpt = False,
) -> None:
    """Show a robot's joints, limits, motors and its standard and base parameter counts."""
    from sysid.regressor import format_inspection, inspect_robot

    spec = load_robot_from_cli(robot, motors, joints, lock)
    info = inspect_robot(spec, [t.strip() for t in friction.split(",") if t.strip()])
    if json_out:
        print_json(info)
    else:
        typer.echo(format_inspection(info, show_base=base))


def register(app: typer.Typer) -> None:
    """Add the model commands to the app."""
    app.command("models")(models)
    app.command("inspect")(inspect)
