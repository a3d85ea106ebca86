"""`sysid import`: a ROS 2 bag (MCAP) or a CSV log -> a dataset on a uniform grid."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated, Any

import typer

from sysid_cli.common import JointsOpt, JsonOpt, LockOpt, MotorsOpt, load_robot_from_cli, print_json

__all__ = ["register"]

_CSV = "CSV logs"
_BAG = "ROS 2 bags"


def import_(
    src: Annotated[Path, typer.Argument(help="CSV log, ROS 2 bag directory or .mcap file (never modified).")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Dataset file to write (.mcap).")],
    robot: Annotated[str, typer.Option("--robot", help="Bundled robot name (see `sysid models`) or URDF path.")],
    motors: MotorsOpt = None,
    joints: JointsOpt = None,
    lock: LockOpt = None,
    fmt: Annotated[str, typer.Option("--format", help="auto (by suffix and content), csv or bag.")] = "auto",
    joint_map: Annotated[
        list[str] | None, typer.Option("--map", help="Rename a log joint: LOG_NAME=MODEL_NAME (repeatable).")
    ] = None,
    strict: Annotated[bool, typer.Option("--strict", help="Fail on log joints the model lacks (default: ignore).")] = False,
    rate: Annotated[float | None, typer.Option("--rate", help="Grid rate [Hz] (default: from the median step).")] = None,
    max_gap: Annotated[float, typer.Option("--max-gap", help="Longest step interpolated across, in s.")] = 0.1,
    interp: Annotated[str, typer.Option("--interp", help="Position interpolation: cubic or linear.")] = "cubic",
    drop_nonfinite: Annotated[
        bool, typer.Option("--drop-nonfinite", help="Drop samples holding NaN/inf instead of failing.")
    ] = False,
    time_col: Annotated[str | None, typer.Option("--time-col", help="CSV: time column name or index (default: t).")] = None,
    time_unit: Annotated[str | None, typer.Option("--time-unit", help="CSV: s, ms, us or ns (default: s).")] = None,
    angle_unit: Annotated[
        str | None, typer.Option("--angle-unit", help="CSV: rad or deg, also for velocities (default: rad).")
    ] = None,
    position: Annotated[
        str | None, typer.Option("--position", help="CSV: position column template (default: '{joint}.q').")
    ] = None,
    velocity: Annotated[
        str | None,
        typer.Option("--velocity", help="CSV: velocity template (default: '{joint}.dq' if present); '' derives it."),
    ] = None,
    current: Annotated[
        str | None, typer.Option("--current", help="CSV: motor current template, e.g. '{joint}.i'.")
    ] = None,
    torque: Annotated[
        str | None, typer.Option("--torque", help="CSV: joint torque template (N·m), e.g. '{joint}.tau'.")
    ] = None,
    current_unit: Annotated[str | None, typer.Option("--current-unit", help="CSV: A or mA (default: A).")] = None,
    no_header: Annotated[bool, typer.Option("--no-header", help="CSV: no header line (needs --columns).")] = False,
    columns: Annotated[
        Path | None,
        typer.Option("--columns", help="CSV: YAML/JSON column map: time index and, per joint, position, velocity, "
                     "current or torque indices (or header names)."),
    ] = None,
    delimiter: Annotated[
        str | None, typer.Option("--delimiter", help="CSV: field separator (default: ','); 'tab' for tabs.")
    ] = None,
    topic: Annotated[
        str | None, typer.Option("--topic", help="Bag: JointState topic with the positions (default: /joint_states).")
    ] = None,
    current_from: Annotated[
        str | None,
        typer.Option("--current-from", help="Bag: 'effort' of --topic (default), or another JointState TOPIC."),
    ] = None,
    effort_unit: Annotated[
        str | None,
        typer.Option("--effort-unit", help="Bag (required): the effort holds a current in A or mA, or a torque in Nm."),
    ] = None,
    stamp: Annotated[
        str | None, typer.Option("--stamp", help="Bag: header stamps or log (receive) times (default: header).")
    ] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No notes or summary on stderr.")] = False,
    json_out: JsonOpt = False,
) -> None:
    """Import a ROS 2 bag or a CSV log: match joints, drop repeats, resample onto a uniform grid, τ = N·K·I."""
    from sysid.acquisition.import_bag import BagOptions
    from sysid.acquisition.import_common import ImportOptions, parse_joint_map
    from sysid.acquisition.import_csv import CsvOptions, load_column_map
    from sysid.acquisition.importer import detect_format, import_to_file
    from sysid.acquisition.resample import CleanOptions
    from sysid.errors import InputError

    from sysid.atomic import check_output

    check_output(output, inputs=(src,), example="dataset.mcap")
    kind = detect_format(src) if fmt == "auto" else fmt
    csv_flags: dict[str, Any] = {"--time-col": time_col, "--time-unit": time_unit, "--angle-unit": angle_unit,
                                 "--position": position, "--velocity": velocity, "--current": current,
                                 "--torque": torque, "--current-unit": current_unit, "--columns": columns,
                                 "--delimiter": delimiter, "--no-header": no_header or None}
    bag_flags: dict[str, Any] = {"--topic": topic, "--current-from": current_from, "--effort-unit": effort_unit,
                                 "--stamp": stamp}
    wrong = csv_flags if kind == "bag" else bag_flags if kind == "csv" else {}
    stray = [flag for flag, value in wrong.items() if value is not None]
    if stray:
        raise InputError(f"{stray[0]} applies to {_CSV if kind == 'bag' else _BAG}, and {src} is a "
                         f"{'ROS 2 bag' if kind == 'bag' else 'CSV log'}; drop the flag or give --format")
    options = ImportOptions(parse_joint_map(joint_map), strict,
                            CleanOptions(rate, max_gap, interp, drop_nonfinite))  # type: ignore[arg-type]
    csv_options = bag_options = None
    if kind == "csv":
        given = {"time_col": time_col, "time_unit": time_unit, "angle_unit": angle_unit, "position": position,
                 "velocity": velocity, "current": current, "torque": torque, "current_unit": current_unit,
                 "delimiter": "\t" if delimiter in ("tab", "\\t") else delimiter}
        csv_options = CsvOptions(**{k: v for k, v in given.items() if v is not None}, header=not no_header,
                                 columns=load_column_map(columns) if columns else None)
    elif kind == "bag":
        if effort_unit is None:
            raise InputError(f"{src}: a ROS 2 bag needs --effort-unit A|mA|Nm: say whether the effort field holds "
                             "a current (A, mA) or a joint torque (Nm)")
        given = {"topic": topic, "current_from": current_from, "stamp": stamp}
        bag_options = BagOptions(effort_unit, **{k: v for k, v in given.items() if v is not None})  # type: ignore[arg-type]
    spec = load_robot_from_cli(robot, motors, joints, lock)
    result = import_to_file(src, output, spec, fmt=kind, csv=csv_options, bag=bag_options,  # type: ignore[arg-type]
                            options=options)
    if not quiet:
        for note in result.notes:
            sys.stderr.write(f"sysid: note: {note}\n")
        sys.stderr.write(f"sysid: {result.summary}\n")
    if json_out:
        print_json(result.as_dict())
        return
    ds = result.dataset
    typer.echo(f"wrote {result.output}: {ds.n_samples} samples x {ds.n_joints} joints at "
               f"{ds.metadata['rate_hz']:.6g} Hz, {ds.metadata['measured']} measured")


def register(app: typer.Typer) -> None:
    """Add `sysid import` to the app."""
    app.command("import")(import_)
