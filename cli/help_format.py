"""Plain-text help with option panels, and the one-line command summaries of ``sysid --help``.

Typer draws its ``rich_help_panel`` groups only through rich, whose imports cost 0.3-0.4 s on
every ``--help`` (``tests/test_import_time.py`` keeps rich out of help). :class:`PanelCommand`
renders the same groups with click's own formatter: each option goes under the panel its
declaration names (``rich_help_panel=``), else under the panel its command's table assigns
to it by parameter name, else under "Options". The arguments come first, ``--json`` and
``--help`` last.
"""

from __future__ import annotations

from typing import Any

from typer.core import TyperCommand

__all__ = ["PANELS", "SUMMARIES", "PanelCommand"]

#: Command -> panel -> parameter names (Python names) shown under that panel, in this order.
PANELS: dict[str, dict[str, tuple[str, ...]]] = {
    "fit": {
        "Data": ("output", "validate", "check_only"),
        "Model": ("motors", "joints", "lock", "friction", "stribeck_velocity"),
        "Preprocessing": ("cutoff", "decimate", "velocity", "torque_filter"),
        "Solver": ("bounds", "prior", "solver", "weighting", "consistency", "regularization", "workers", "scheduler"),
        "Payload and drive gains": ("payload", "arm_params", "drive_gains", "loaded", "known_payload", "motors_out"),
    },
    "import": {
        "Data": ("output", "robot", "motors", "joints", "lock", "quiet"),
    },
    "excite": {
        "Data": ("output", "plot", "force", "quiet"),
        "Model": ("motors", "joints", "lock", "environment", "clearance"),
        "Trajectory": ("preset", "periods", "rate", "harmonics", "omega_f", "window", "seed"),
        "Optimizer (--preset optimized)": ("time_limit", "max_iter", "starts", "workers"),
        "Payload": ("payload",),
    },
}

#: Command -> its summary in ``sysid --help`` (one line at 80 columns).
SUMMARIES: dict[str, str] = {
    "models": "List the bundled robots; prepare regressor kernels.",
    "inspect": "Show a robot's joints, limits, motors and parameters.",
    "excite": "Design a Fourier excitation trajectory within the limits.",
    "record": "Run a trajectory and record it as a dataset (.mcap).",
    "recover": "Save the samples of a killed recording (.partial).",
    "import": "Import a log (ROS 2 bag, CSV, ...) as a dataset (.mcap).",
    "fit": "Identify inertial and friction parameters (bounded QP).",
    "export": "Export params.json as JSON, YAML, URDF or MJCF.",
    "check": "Check that a URDF, MJCF or robot is physical.",
    "replay": "Replay the momentum observer on a recorded log.",
    "scenario": "Simulate an interaction scenario (alpha, handshake, hug).",
    "demo": "Run the whole pipeline on the bundled default robot.",
    "report": "Write one self-contained HTML report of a run folder.",
    "reach": "Reach a Cartesian target with one arm in simulation.",
    "bench": "Measure the hot paths and the whole job against floors.",
}

_LAST = ("json_out", "help")


def _panel_of(param: Any, table: dict[str, tuple[str, ...]]) -> str:
    own = getattr(param, "rich_help_panel", None)
    if own:
        return own
    return next((panel for panel, names in table.items() if param.name in names), "Options")


class PanelCommand(TyperCommand):
    """A Typer command whose plain help lists its options in panels (see the module docstring)."""

    def format_options(self, ctx: Any, formatter: Any) -> None:
        """Write ``Arguments``, then one section per panel, then the remaining options."""
        table = PANELS.get(self.name or "", {})
        order = {name: i for i, name in enumerate(n for names in table.values() for n in names)}
        arguments: list[tuple[str, str]] = []
        panels: dict[str, list[tuple[int, tuple[str, str]]]] = {name: [] for name in table}
        last: list[tuple[str, str]] = []
        for position, param in enumerate(self.get_params(ctx)):
            record = param.get_help_record(ctx)
            if record is None:
                continue
            if param.param_type_name == "argument":
                arguments.append(record)
            elif param.name in _LAST:
                last.append(record)
            else:
                panel = _panel_of(param, table)
                panels.setdefault(panel, []).append((order.get(param.name, len(order) + position), record))
        if arguments:
            with formatter.section("Arguments"):
                formatter.write_dl(arguments)
        panels["Options"] = panels.pop("Options", []) + [(1 << 30, r) for r in last]
        for panel, rows in panels.items():
            if rows:
                with formatter.section(panel):
                    formatter.write_dl([r for _, r in sorted(rows, key=lambda item: item[0])])
