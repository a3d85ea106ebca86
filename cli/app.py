"""The ``sysid`` Typer application and its entry point."""

from __future__ import annotations

import contextlib
import os
import sys

import typer
from typer.core import TyperCommand

from sysid_cli.common import STOP, stop_code
from sysid_cli import bench_cmds
from sysid_cli import check_cmds
from sysid_cli import excite_cmds
from sysid_cli import fit_cmds
from sysid_cli import import_cmds
from sysid_cli import model_cmds
from sysid_cli import reach_cmds
from sysid_cli import report_cmds
from sysid_cli import record_cmds
from sysid_cli import runtime_cmds
from sysid_cli.help_format import SUMMARIES, PanelCommand

__all__ = ["app", "main", "run"]

def _version(value: bool) -> None:
    if value:
        from importlib.metadata import PackageNotFoundError, version

        try:
            typer.echo(f"sysid {version('sysid')}")
        except PackageNotFoundError:  # running from a source tree that was never installed
            typer.echo("sysid (not installed)")
        raise typer.Exit(0)


app = typer.Typer(
    name="sysid",
    help="Robot system identification from motor current: excite, record/import, fit, export, replay, report.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    # Plain click help: rendering it with rich costs 0.3-0.4 s of imports on every `--help`.
    rich_markup_mode=None,
    context_settings={"help_option_names": ["-h", "--help"]},
)
# One line per command module, in pipeline order; each module's register() adds its commands.


@app.callback()
def _root(version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                       help="Print the version and exit.")) -> None:
    """Robot system identification from motor current: excite, record/import, fit, export, replay, report."""


model_cmds.register(app)
excite_cmds.register(app)
record_cmds.register(app)
import_cmds.register(app)
fit_cmds.register(app)
check_cmds.register(app)
runtime_cmds.register(app)
report_cmds.register(app)
reach_cmds.register(app)
bench_cmds.register(app)
for _command in app.registered_commands:  # plain help in panels; one-line summaries in `sysid --help`
    _command.cls = PanelCommand if _command.cls in (None, TyperCommand) else _command.cls
    _command.short_help = _command.short_help or SUMMARIES.get(_command.name or "")


# typer ships its own click: find its exception classes through a public one
_USAGE_ERROR = next(c for c in typer.BadParameter.__mro__ if c.__name__ == "UsageError")
_CLICK_EXCEPTION = next(c for c in typer.BadParameter.__mro__ if c.__name__ == "ClickException")


def _stop(signum: int, frame) -> None:  # noqa: ANN001
    """SIGINT and SIGTERM (``timeout``, CI, a service manager) end a command alike: the command's
    own clean-up runs (KeyboardInterrupt), then one line and exit code 130 or 143. A second signal
    during that clean-up is ignored (it would escape the handlers as a traceback)."""
    if STOP["signal"] is not None:
        return
    STOP["signal"] = signum
    raise KeyboardInterrupt


def _stopped() -> int:
    """The one line (unless the command said its own) and exit code of a command stopped by a signal."""
    code = stop_code()
    if not STOP["said"]:
        sys.stderr.write("sysid: terminated (SIGTERM)\n" if code == 143 else "sysid: interrupted\n")
    return code


def main(argv: list[str] | None = None, *, exiting: bool = False) -> int:
    """Run the CLI; a :class:`sysid.errors.SysidError` becomes one stderr line and exit code 2.

    Ctrl-C (SIGINT) and SIGTERM stop a command with one line and exit code 130 or 143; outputs
    are only ever renamed into place complete, so a stopped command leaves the old ones as they were.

    Args:
        argv: the arguments (default ``sys.argv[1:]``).
        exiting: the process ends once this returns (the console script): a signal arriving
            after the command has finished is then ignored, so its exit code stays the command's
            (restoring the default SIGTERM action would let a late SIGTERM kill the finished
            process). Otherwise (a caller in-process) the previous handlers are restored.
    """
    import signal
    import warnings

    from sysid.errors import SysidError
    from sysid.heap import release_large_arrays
    from sysid.threads import one_blas_thread_by_default

    one_blas_thread_by_default()
    release_large_arrays()
    if "_SYSID_COMPLETE" in os.environ:  # shell completion (docs: Getting started); costs nothing otherwise
        from typer.completion import completion_init

        completion_init()

    def one_line_warning(message, category, filename, lineno, file=None, line=None):  # noqa: ANN001
        sys.stderr.write(f"sysid: warning: {' '.join(str(message).split())}\n")

    warnings.showwarning = one_line_warning
    STOP.update(signal=None, said=False)
    previous = {}
    with contextlib.suppress(ValueError):  # not the main thread (a test's runner): no handlers
        for signum in (signal.SIGINT, signal.SIGTERM):
            if signal.getsignal(signum) in (signal.default_int_handler, signal.SIG_DFL):
                previous[signum] = signal.signal(signum, _stop)
    everything = app.registered_commands
    app.registered_commands = _invoked(everything, sys.argv[1:] if argv is None else argv)
    try:
        rc = app(args=argv, prog_name="sysid", standalone_mode=False)
    except _USAGE_ERROR as exc:  # a bad flag or value: one line too, not click's framed box
        if exc.ctx is not None and type(exc).__name__ == "NoArgsIsHelpError":
            sys.stderr.write(exc.ctx.get_help() + "\n")
            return 2
        where = exc.ctx.command_path if exc.ctx is not None else "sysid"
        text = SysidError.shorten(' '.join(exc.format_message().split()).rstrip('.'))
        sys.stderr.write(f"sysid: error: {text}; see `{where} --help`\n")
        return 2
    except (typer.Abort, KeyboardInterrupt):  # Ctrl-C or SIGTERM outside a command's own handling
        return _stopped()
    except _CLICK_EXCEPTION as exc:
        sys.stderr.write(f"sysid: error: {' '.join(exc.format_message().split())}\n")
        return exc.exit_code if exc.exit_code != 1 else 2
    except typer.Exit as exc:
        return _stopped() if STOP["signal"] is not None else int(exc.exit_code or 0)
    except SysidError as exc:
        sys.stderr.write(f"sysid: error: {' '.join(str(exc).split())}\n")
        return 2
    except OSError as exc:  # the file system refused (full disk, permissions changed mid-run): one line
        where = f"{exc.filename}: " if exc.filename else ""
        sys.stderr.write(f"sysid: error: {where}{exc.strerror or exc}; check the path and free space\n")
        return 2
    except SystemExit as exc:
        return int(exc.code or 0) if not isinstance(exc.code, str) else 1
    finally:
        app.registered_commands = everything
        for signum, handler in previous.items():
            signal.signal(signum, signal.SIG_IGN if exiting else handler)
    if STOP["signal"] is not None:  # typer turns a KeyboardInterrupt into a silent exit code 130
        return _stopped()
    return rc if isinstance(rc, int) else 0


def _invoked(commands: list, argv: list[str]) -> list:
    """The one command ``argv`` names, when it names one, else all of them.

    Typer builds a click command from every registered function's signature at each start (0.1 s
    for sysid's 15 commands, most of a `sysid fit`'s CLI overhead); a run needs only the one it
    invokes. ``sysid --help``, no command, or a misspelt one keep every command (the help lists
    them, click suggests the nearest).
    """
    name = next((a for a in argv if not a.startswith("-")), None)
    chosen = [c for c in commands if (c.name or c.callback.__name__) == name]
    return chosen if len(chosen) == 1 else commands


def run() -> None:
    """Console-script entry point: the command's exit code, by ``os._exit`` once stdout and stderr are flushed.

    Every output is complete and renamed into place, and every worker joined, before ``main``
    returns, so nothing is left for the interpreter's teardown but freeing the modules
    (pinocchio's, numpy's, the command's arrays: 0.04-0.05 s of a 0.7 s fit). And a command
    stopped by a signal must end so: CPython keeps a KeyboardInterrupt raised inside a nested
    evaluation (an extension module's) as "unhandled" and, at interpreter exit, would replace exit
    code 130/143 by death by SIGINT. A stream that cannot be flushed (a closed pipe) makes the
    exit code 120, as the interpreter's own exit would. Under a profiler or a tracer (cProfile,
    coverage: they write their results at exit) a command that was not stopped exits normally.
    """
    code = main(exiting=True)
    if STOP["signal"] is None and (sys.getprofile() is not None or sys.gettrace() is not None):
        raise SystemExit(code)
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except Exception:  # noqa: BLE001 - the interpreter's own rule at exit
            code = code or 120
    os._exit(code)


if __name__ == "__main__":
    run()
