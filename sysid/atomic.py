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

__all__ = ["atomic_write", "atomic_write_text", "check_output", "umask_mode", "write_temporary"]


def check_output(path: str | os.PathLike[str], *, option: str = "-o", folder: bool = False,
                 inputs: tuple[str | os.PathLike[str], ...] = (), example: str = "out") -> Path:
    """Check that ``path`` can be written before any work is done; return it as a :class:`Path`.

    Args:
        path: the output file (or, with ``folder``, the output folder).
        option: the option that named it, for the message (``-o``, ``--plot``, ...).
        folder: the output is a folder (it may exist as one; it may not be a file).
        inputs: input files the output may not replace.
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
        with contextlib.suppress(OSError):
            if Path(given).exists() and path.exists() and os.path.samefile(given, path):
                raise OutputPathError(f"{where}: would overwrite the input {given} (inputs are never modified); "
                                      "choose another output name")
    return path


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
