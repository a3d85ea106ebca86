"""The options that say how a log maps onto the robot: shared by `sysid import` and `sysid fit`.

Each is an ``Annotated`` alias so both commands declare the same flags with the same help;
:func:`log_mapping_from_cli` turns their values (and ``--mapping FILE``) into a
:class:`sysid.acquisition.import_mapping.LogMapping`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal

import typer

__all__ = [
    "AngleUnitOpt", "ColumnsOpt", "CurrentFromOpt", "CurrentOpt", "CurrentUnitOpt", "DelimiterOpt", "DropNonfiniteOpt",
    "EffortUnitOpt", "FormatOpt", "InterpOpt", "JointMapOpt", "MappingOpt", "MaxGapOpt", "NoHeaderOpt", "PositionOpt",
    "RateOpt", "StampOpt", "StrictOpt", "TimeColOpt", "TimeUnitOpt", "TopicOpt", "TorqueOpt", "VelocityOpt", "JointTorqueOpt",
    "log_mapping_from_cli",
]

_P = "Import (how a log maps onto the robot)"  # help panel of these options

MappingOpt = Annotated[Path | None, typer.Option("--mapping", rich_help_panel=_P, help=(
    "YAML/JSON file holding the options below once (keys: the flag names, e.g. 'time-col: Time'); "
    "flags override it."))]
FormatOpt = Annotated[Literal["auto", "csv", "bag"] | None, typer.Option("--format", rich_help_panel=_P,
                                               help="auto (by suffix and content), csv or bag.")]
JointMapOpt = Annotated[list[str] | None, typer.Option("--map", rich_help_panel=_P,
                                                       help="Rename a log joint: LOG_NAME=MODEL_NAME (repeatable).")]
StrictOpt = Annotated[bool, typer.Option("--strict", rich_help_panel=_P,
                                         help="Fail on log joints the model lacks (default: ignore).")]
RateOpt = Annotated[float | None, typer.Option("--rate", rich_help_panel=_P, help=(
    "Grid rate [Hz] (default: the median step's, a round rate within 2 % for irregular logs)."))]
MaxGapOpt = Annotated[float | None, typer.Option("--max-gap", rich_help_panel=_P,
                                                 help="Longest step interpolated across, in s (default 0.1).")]
InterpOpt = Annotated[Literal["cubic", "linear"] | None, typer.Option("--interp", rich_help_panel=_P,
                                               help="Position interpolation: cubic (default) or linear.")]
DropNonfiniteOpt = Annotated[bool, typer.Option("--drop-nonfinite", rich_help_panel=_P,
                                                help="Drop samples holding NaN/inf instead of failing.")]
TimeColOpt = Annotated[str | None, typer.Option("--time-col", rich_help_panel=_P,
                                                help="CSV: time column name or index (default: t).")]
TimeUnitOpt = Annotated[Literal["s", "ms", "us", "ns", "samples"] | None, typer.Option("--time-unit", rich_help_panel=_P, help=(
    "CSV: s, ms, us, ns, or samples (a sample index; give --rate) (default: s)."))]
AngleUnitOpt = Annotated[Literal["rad", "deg"] | None, typer.Option("--angle-unit", rich_help_panel=_P,
                                                  help="CSV: rad or deg, also for velocities (default: rad).")]
PositionOpt = Annotated[str | None, typer.Option("--position", rich_help_panel=_P,
                                                 help="CSV: position column template (default: '{joint}.q').")]
VelocityOpt = Annotated[str | None, typer.Option("--velocity", rich_help_panel=_P, help=(
    "CSV: velocity template (default: '{joint}.dq' if present); '' derives it."))]
CurrentOpt = Annotated[str | None, typer.Option("--current", rich_help_panel=_P,
                                                help="CSV: motor current template, e.g. '{joint}.i'.")]
TorqueOpt = Annotated[str | None, typer.Option("--torque", rich_help_panel=_P,
                                               help="CSV: joint torque template (N·m), e.g. '{joint}.tau'.")]
JointTorqueOpt = Annotated[str | None, typer.Option("--joint-torque", rich_help_panel=_P, help=(
    "CSV: joint-torque sensor template (N·m) beside --current, e.g. 'Torque{joint}' (kept as the "
    "dataset's tau_sensor; fit --drive-gains sensor uses it)."))]
CurrentUnitOpt = Annotated[Literal["A", "mA"] | None, typer.Option("--current-unit", rich_help_panel=_P,
                                                    help="CSV: A or mA (default: A).")]
NoHeaderOpt = Annotated[bool, typer.Option("--no-header", rich_help_panel=_P,
                                           help="CSV: no header line (needs --columns).")]
ColumnsOpt = Annotated[Path | None, typer.Option("--columns", rich_help_panel=_P, help=(
    "CSV: YAML/JSON column map: time index and, per joint, position, velocity, current or torque indices "
    "(or header names)."))]
DelimiterOpt = Annotated[str | None, typer.Option("--delimiter", rich_help_panel=_P,
                                                  help="CSV: field separator (default: ','); 'tab' for tabs.")]
TopicOpt = Annotated[str | None, typer.Option("--topic", rich_help_panel=_P, help=(
    "Bag: JointState topic with the positions (default: /joint_states)."))]
CurrentFromOpt = Annotated[str | None, typer.Option("--current-from", rich_help_panel=_P, help=(
    "Bag: 'effort' of --topic (default), or another JointState TOPIC."))]
EffortUnitOpt = Annotated[Literal["A", "mA", "Nm"] | None, typer.Option("--effort-unit", rich_help_panel=_P, help=(
    "Bag (required): the effort holds a current in A or mA, or a torque in Nm."))]
StampOpt = Annotated[Literal["header", "log"] | None, typer.Option("--stamp", rich_help_panel=_P,
                                              help="Bag: header stamps or log (receive) times (default: header).")]


#: Python parameter name of a command -> flag name (no dashes) of the log mapping.
_PARAMS = {"fmt": "format", "joint_map": "map", "strict": "strict", "rate": "rate", "max_gap": "max-gap",
           "interp": "interp", "drop_nonfinite": "drop-nonfinite", "time_col": "time-col", "time_unit": "time-unit",
           "angle_unit": "angle-unit", "position": "position", "log_velocity": "velocity", "current": "current",
           "torque": "torque", "joint_torque": "joint-torque", "current_unit": "current-unit", "no_header": "no-header", "columns": "columns",
           "delimiter": "delimiter", "topic": "topic", "current_from": "current-from", "effort_unit": "effort-unit",
           "stamp": "stamp"}


def log_mapping_from_cli(params: dict[str, Any], velocity_param: str = "log_velocity"):
    """The :class:`~sysid.acquisition.import_mapping.LogMapping` of a command's parameters.

    Args:
        params: the command's parameters by Python name (its ``locals()``): ``mapping`` and the
            option names of this module (``fmt``, ``joint_map``, ``time_col``, ...).
        velocity_param: the parameter holding the CSV velocity template (``velocity`` in
            ``sysid import``, ``log_velocity`` in ``sysid fit``, whose ``--velocity`` is the fit's).
    """
    from sysid.acquisition.import_mapping import log_mapping

    names = {**_PARAMS, velocity_param: "velocity"}
    if velocity_param != "log_velocity":
        names.pop("log_velocity")
    return log_mapping({flag: params.get(name) for name, flag in names.items()}, params.get("mapping"))
