"""`sysid import`: a ROS 2 bag (MCAP) or a CSV log -> a dataset on a uniform grid."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from sysid_cli.common import JointsOpt, JsonOpt, LockOpt, MotorsOpt, load_robot_from_cli, print_json
from sysid_cli.log_options import (AngleUnitOpt, ColumnsOpt, CurrentFromOpt, CurrentOpt, CurrentUnitOpt, DelimiterOpt,
                                   DropNonfiniteOpt, EffortUnitOpt, FormatOpt, InterpOpt, JointMapOpt, MappingOpt,
                                   MaxGapOpt, NoHeaderOpt, PositionOpt, RateOpt, StampOpt, StrictOpt, TimeColOpt,
                                   TimeUnitOpt, TopicOpt, TorqueOpt, JointTorqueOpt, VelocityOpt, log_mapping_from_cli)

__all__ = ["register"]

def import_(
    src: Annotated[Path, typer.Argument(help="CSV log (.csv or .csv.gz), ROS 2 bag directory or .mcap file "
                                             "(never modified).")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Dataset file to write (.mcap).")],
    robot: Annotated[str, typer.Option("--robot", help="Bundled robot name (see `sysid models`) or URDF path.")],
    motors: MotorsOpt = None,
    joints: JointsOpt = None,
    lock: LockOpt = None,
    mapping: MappingOpt = None,
    fmt: FormatOpt = None,
    joint_map: JointMapOpt = None,
    strict: StrictOpt = False,
    rate: RateOpt = None,
    max_gap: MaxGapOpt = None,
    interp: InterpOpt = None,
    drop_nonfinite: DropNonfiniteOpt = False,
    time_col: TimeColOpt = None,
    time_unit: TimeUnitOpt = None,
    angle_unit: AngleUnitOpt = None,
    position: PositionOpt = None,
    velocity: VelocityOpt = None,
    current: CurrentOpt = None,
    torque: TorqueOpt = None,
    joint_torque: JointTorqueOpt = None,
    current_unit: CurrentUnitOpt = None,
    no_header: NoHeaderOpt = False,
    columns: ColumnsOpt = None,
    delimiter: DelimiterOpt = None,
    topic: TopicOpt = None,
    current_from: CurrentFromOpt = None,
    effort_unit: EffortUnitOpt = None,
    stamp: StampOpt = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No notes or summary on stderr.")] = False,
    drives: Annotated[Path | None, typer.Option(
        "--drives", help="drives.yaml: SRC is a CAN trace (.asc, .blf, candump .log) of CiA 402 drives mapped as "
        "sysid record --drives maps them; its PDOs are decoded into the dataset.")] = None,
    json_out: JsonOpt = False,
) -> None:
    """Import a ROS 2 bag or a CSV log: match joints, check plausibility, drop repeats and stale rows, resample
    onto a uniform grid, τ = N·K·I.

    SRC is a regular file or a bag folder (not a pipe or device). A CSV log, gzipped or not, may hold
    (or inflate to) at most 1 GiB (SYSID_MAX_INPUT_BYTES overrides it); the resampled grid must fit in a
    quarter of the free memory (SYSID_MEMORY_BUDGET_BYTES) and be at most 100 times the log's own rate."""
    from sysid.acquisition.importer import import_to_file

    from sysid.atomic import check_output, check_outputs

    check_output(output, inputs=(src,), example="dataset.mcap")
    check_outputs({"-o": output}, inputs=(src, Path(robot), motors, mapping, columns, drives))
    if drives is not None:
        _import_trace(src, output, drives, load_robot_from_cli(robot, motors, joints, lock), quiet, json_out)
        return
    if src.suffix.lower() in (".asc", ".blf", ".trc"):
        from sysid.errors import InputError

        raise InputError(f"{src}: a CAN trace is decoded with the drives file that maps its PDOs: add --drives "
                         "drives.yaml")
    log = log_mapping_from_cli(locals(), velocity_param="velocity")
    spec = load_robot_from_cli(robot, motors, joints, lock)
    result = import_to_file(src, output, spec, mapping=log)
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


def _import_trace(src: Path, output: Path, drives: Path, spec, quiet: bool, json_out: bool) -> None:
    """``import --drives``: decode a CAN trace."""
    from sysid.acquisition.canopen.trace import import_trace
    from sysid.model.drives_yaml import load_drives

    result = import_trace(src, spec, load_drives(drives), output)
    if json_out:
        print_json(result.as_dict())
        return
    ds = result.dataset
    typer.echo(f"wrote {result.output}: {ds.n_samples} samples x {ds.n_joints} joints from {result.frames} CAN "
               f"frames ({result.syncs} SYNC)")


def register(app: typer.Typer) -> None:
    """Add `sysid import` to the app."""
    app.command("import")(import_)
