"""The one output-path policy: check the target first, write a temporary file beside it, rename.

Every command checks its outputs with :func:`check_output` before any work (a directory where a
file is expected, a missing parent folder or a folder it cannot write in is one line and exit
code 2, not a traceback after minutes of computing), then writes with :func:`atomic_write` (or
:func:`write_temporary` for outputs of several files). A crash or a refused input never leaves a
half-written file under the final name, and the final name is replaced only by a complete file.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO

from sysid.errors import OutputPathError

__all__ = ["atomic_write", "atomic_write_text", "check_output", "check_outputs", "check_sidecar", "umask_mode",
           "write_temporary"]


def check_output(path: str | os.PathLike[str], *, option: str = "-o", folder: bool = False,
                 inputs: tuple[str | os.PathLike[str], ...] = (), example: str = "out") -> Path:
    """Check that ``path`` can be written before any work is done; return it as a :class:`Path`.

    Args:
        path: the output file (or, with ``folder``, the output folder).
        option: the option that named it, for the message (``-o``, ``--plot``, ...).
        folder: the output is a folder (it may exist as one; it may not be a file).
        inputs: input files the output may not replace (None entries are skipped).
        example: a file name for the hint when ``path`` is a directory (``params.json``).

    Raises:
        OutputPathError: the path names a directory (file output) or a file (folder output), its
            parent folder is missing or not a folder, the process cannot create files there, or it
            is one of ``inputs``.
    """
    path = Path(path)
    where = f"{option} {path}"
    if not str(path).strip() or path.name in ("", ".", ".."):
        raise OutputPathError(f"{where}: not a file name; give a path such as out/result.json")
    if folder and path.exists() and not path.is_dir():
        raise OutputPathError(f"{where}: exists and is not a folder; choose a folder name")
    if not folder and path.is_dir():
        raise OutputPathError(f"{where}: is a directory; give a file name inside it, e.g. {path / example}")
    parent = path.absolute().parent
    if not parent.exists():
        raise OutputPathError(f"{where}: folder {parent} does not exist; create it first or choose another path")
    if not parent.is_dir():
        raise OutputPathError(f"{where}: {parent} is not a folder; choose another path")
    try:  # a real probe: os.access() says yes to root even where the file system refuses
        fd, probe = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".probe", dir=parent)
    except OSError as exc:
        raise OutputPathError(f"{where}: cannot write in {parent} ({exc.strerror}); "
                              "choose a writable folder") from None
    os.close(fd)
    os.unlink(probe)
    for given in inputs:
        if given is None:
            continue
        with contextlib.suppress(OSError):
            if Path(given).exists() and path.exists() and os.path.samefile(given, path):
                raise OutputPathError(f"{where}: would overwrite the input {given} (inputs are never modified); "
                                      "choose another output name")
    return path


def check_outputs(outputs: dict[str, str | os.PathLike[str] | None], *,
                  inputs: tuple[str | os.PathLike[str] | None, ...] = ()) -> None:
    """:func:`check_output` for every file a command writes, sidecars included.

    Each output is checked against every input (a given path that is ``None`` or not a file is
    skipped) and against the other outputs: two options naming one file would have the second
    write replace the first.

    Args:
        outputs: option (``-o``, ``--plot``, ``sidecar``) -> the file it writes (None: not written).
        inputs: every file the command reads.

    Raises:
        OutputPathError: an output is an input, two outputs are one file, or :func:`check_output`
            refuses one.
    """
    given = tuple(str(i) for i in inputs if i is not None and Path(i).is_file())
    seen: dict[str, str] = {}
    for option, path in outputs.items():
        if path is None:
            continue
        check_output(path, option=option, inputs=given)
        key = os.path.abspath(path)
        if key in seen:
            raise OutputPathError(f"{option} {path}: is also the file of {seen[key]}; give each output its own name")
        seen[key] = option


def check_sidecar(path: str | os.PathLike[str], schema: str, *, written_for: str) -> None:
    """Refuse to replace an existing file that is not a sidecar of the ``schema`` kind.

    A command writing ``traj.csv`` also writes ``traj.json`` beside it; a ``traj.json`` that is
    something else (a params file, an environment) is never silently replaced.

    Args:
        path: the sidecar file.
        schema: the ``"schema"`` value of the JSON sidecars it may replace (``sysid.trajectory/1``).
        written_for: the option and file the sidecar belongs to, for the message (``-o traj.csv``).

    Raises:
        OutputPathError: ``path`` exists and is not a JSON object with that schema.
    """
    import json

    path = Path(path)
    if not path.exists() or path.is_dir():
        return  # a directory is check_output's refusal
    try:
        with open(path, "rb") as handle:
            head = handle.read(64 << 20)  # a trajectory sidecar is kilobytes; anything larger is not one
        ok = json.loads(head.decode("utf-8")).get("schema") == schema
    except (OSError, ValueError, UnicodeDecodeError, AttributeError):
        ok = False
    if not ok:
        raise OutputPathError(f"{written_for}: its sidecar {path} exists and is not a {schema} file, so it is never "
                              "replaced; move that file or choose another output name")


def _temporary(target: Path) -> tuple[int, str]:
    """A new temporary file beside ``target`` (the output-path check first)."""
    check_output(target, option="output")
    try:
        return tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    except OSError as exc:
        raise OutputPathError(f"{target}: cannot write in {target.parent} ({exc.strerror}); "
                              "choose a writable folder") from None


def umask_mode() -> int:
    """The permission bits a plainly created file gets (0o666 minus the umask)."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike[str], mode: str = "w") -> Iterator[IO]:
    """Open a temporary file beside ``path``; rename it to ``path`` when the block succeeds."""
    path = Path(path)
    fd, tmp = _temporary(path)
    try:
        with os.fdopen(fd, mode, **({} if "b" in mode else {"encoding": "utf-8"})) as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(tmp, umask_mode())  # mkstemp makes 0600; give the file the usual permissions
        try:
            os.replace(tmp, path)
        except OSError as exc:
            raise OutputPathError(f"{path}: cannot replace it ({exc.strerror}); choose another output path") from None
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write text to ``path`` atomically and return the path."""
    with atomic_write(path) as handle:
        handle.write(text)
    return Path(path)


def write_temporary(target: str | os.PathLike[str], data: str | bytes) -> Path:
    """Write ``data`` to a new temporary file beside ``target`` and return its path.

    For outputs made of several files that must all appear or none: write each with this, then
    ``os.replace`` them in turn (and unlink the temporaries on failure).
    """
    target = Path(target)
    fd, name = _temporary(target)
    try:
        os.fchmod(fd, umask_mode())
        with os.fdopen(fd, "wb" if isinstance(data, bytes) else "w", **({} if isinstance(data, bytes) else
                                                                          {"encoding": "utf-8", "newline": "\n"})) as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(name)
        raise
    return Path(name)
