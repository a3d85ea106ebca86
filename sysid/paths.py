"""Inputs read safely: regular files only, bounded in size and inflation, paths kept inside their folder.

Every input sysid reads whole into memory (a CSV log, a URDF or MJCF, a YAML or JSON file) goes
through :func:`read_input_bytes` (or :func:`read_input_text`), and every input it streams (an MCAP dataset or bag) through
:func:`check_input` first:

- **Regular files only.** A FIFO, a character device (``/dev/zero``, ``/dev/urandom``), a socket
  or a process substitution (``<(cat log.csv)``, a pipe) is refused in one line: a pipe can be
  read only once (format sniffing consumed its first bytes) and may never end; a device never
  ends. The check is a ``stat``, which never blocks on a FIFO without a writer. A symlink loop is
  refused in one line too.
- **Bounded size.** A file read whole may hold at most :func:`max_input_bytes` bytes
  (default 1 GiB; the environment variable ``SYSID_MAX_INPUT_BYTES`` overrides it, e.g.
  ``SYSID_MAX_INPUT_BYTES=4e9``), and a compressed one may inflate to at most that many:
  the gzip stream is inflated in pieces and stopped at the limit, never allocated whole first.
  Streamed inputs (MCAP) have no size limit: they are read in bounded blocks.
- **Bounded memory.** :func:`check_allocation` compares an array about to be allocated (a
  resampled log, say) against :func:`memory_budget` (a quarter of the memory available, or
  ``SYSID_MEMORY_BUDGET_BYTES``) before allocating it.
- **Contained paths.** A path found *inside* an input (a bag's ``relative_file_paths``) must stay
  inside that input's folder (:func:`inside`); paths the user passes on the command line are
  the user's choice and are not restricted.
"""

from __future__ import annotations

import errno
import os
import stat
from pathlib import Path

from sysid.errors import FileFormatError, InputError, SysidError

__all__ = ["DEFAULT_MAX_INPUT_BYTES", "check_allocation", "check_input", "inflate_gzip", "inside", "max_input_bytes",
           "memory_budget", "read_input_bytes", "read_input_text", "shown"]

#: The default size limit of a file read whole [bytes] (and of what a compressed one inflates to).
DEFAULT_MAX_INPUT_BYTES = 1 << 30

#: At most this many characters of an input are echoed back in a message.
SHOWN_CHARS = 60


def _bytes_from_env(name: str, default: int) -> int:
    text = os.environ.get(name, "").strip()
    if not text:
        return default
    try:
        value = float(text)
    except ValueError:
        raise InputError(f"{name}={shown(text)}: expected a number of bytes such as 2e9; fix or unset it") from None
    if not (value >= 1 and value < 1e18):
        raise InputError(f"{name}={shown(text)}: expected a number of bytes between 1 and 1e18; fix or unset it")
    return int(value)


def max_input_bytes() -> int:
    """The size limit of an input read whole [bytes]: ``SYSID_MAX_INPUT_BYTES``, else 1 GiB."""
    return _bytes_from_env("SYSID_MAX_INPUT_BYTES", DEFAULT_MAX_INPUT_BYTES)


def memory_budget() -> int:
    """Bytes one array may take: ``SYSID_MEMORY_BUDGET_BYTES``, else a quarter of the memory available
    (the rest is for the copies a computation makes of it and for other processes)."""
    available = 8 << 30
    try:
        with open("/proc/meminfo", encoding="ascii") as stream:
            for line in stream:
                if line.startswith("MemAvailable:"):
                    available = int(line.split()[1]) * 1024
                    break
    except (OSError, ValueError, IndexError):
        pass
    return _bytes_from_env("SYSID_MEMORY_BUDGET_BYTES", available // 4)


def shown(text: object, limit: int = SHOWN_CHARS) -> str:
    """``text`` as a message may echo it: at most ``limit`` printable characters (a 50 MB line of
    NUL bytes is not echoed whole)."""
    text = "".join(c if c.isprintable() else "?" for c in str(text)[:limit + 1])
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _kind(mode: int) -> str:
    if stat.S_ISFIFO(mode):
        return "a pipe or FIFO"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def check_input(path: str | os.PathLike[str], *, what: str = "input", folder_ok: bool = False,
                error: type[SysidError] = FileFormatError) -> Path:
    """Check that ``path`` is a regular file (or, with ``folder_ok``, a folder) without opening it.

    Args:
        path: the input.
        what: how the message names it (``--columns``, ``dataset``, ...).
        folder_ok: a directory is accepted too (a bag folder).
        error: the class raised (a dataset reader raises :class:`sysid.errors.DatasetError`).

    Raises:
        FileFormatError: (or ``error``) missing, a symlink loop, a pipe/FIFO/device/socket, or a
            folder where a file is expected.
    """
    path = Path(path)
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        raise error(f"{what} {path}: no such file; check the path") from None
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise error(f"{what} {path}: a symbolic link that points to itself (a loop); give the file it "
                        "should point to") from None
        raise error(f"{what} {path}: cannot read it ({exc.strerror}); check the path and its permissions") from None
    if stat.S_ISDIR(mode):
        if folder_ok:
            return path
        raise error(f"{what} {path}: is a folder; give a file")
    if not stat.S_ISREG(mode):
        raise error(f"{what} {path}: is {_kind(mode)}, which can be read only once or never ends; save it to a "
                    "regular file first and pass that")
    return path


def _too_big(what: str, path: Path, size: str, limit: int, error: type[SysidError] = FileFormatError) -> SysidError:
    return error(f"{what} {path}: {size}, above the input limit of {limit:,} bytes; split the file, "
                           "or raise the limit with SYSID_MAX_INPUT_BYTES")


def inflate_gzip(raw: bytes, path: Path, what: str = "input", limit: int | None = None,
                 error: type[SysidError] = FileFormatError) -> bytes:
    """The content of a gzip file, inflated in pieces and refused once it passes ``limit`` bytes.

    Raises:
        FileFormatError: (or ``error``) a damaged gzip stream, or more than ``limit`` bytes inflated.
    """
    import zlib

    limit = max_input_bytes() if limit is None else limit
    inflater = zlib.decompressobj(16 + zlib.MAX_WBITS)  # gzip header
    pieces, total, data = [], 0, raw
    try:
        while data:
            piece = inflater.decompress(data, 1 << 20)
            total += len(piece)
            if total > limit:
                raise _too_big(what, path, f"it inflates to more than {limit:,} bytes", limit, error)
            pieces.append(piece)
            data = inflater.unconsumed_tail
            if inflater.eof:  # a second gzip member (concatenated files) starts afresh
                data = inflater.unused_data
                inflater = zlib.decompressobj(16 + zlib.MAX_WBITS) if data else inflater
        if not inflater.eof:
            raise error(f"{what} {path}: a damaged gzip file (it ends before its end marker); compress "
                                  "the log again or give it uncompressed")
    except zlib.error as exc:
        raise error(f"{what} {path}: a damaged gzip file ({exc}); compress the log again or give it "
                              "uncompressed") from None
    return b"".join(pieces)


def read_input_bytes(path: str | os.PathLike[str], *, what: str = "input", gunzip: bool = False,
                     error: type[SysidError] = FileFormatError) -> bytes:
    """The bytes of a regular input file of at most :func:`max_input_bytes` (inflated, with ``gunzip``,
    when they are a gzip stream).

    Raises:
        FileFormatError: (or ``error``) see :func:`check_input`; larger than the limit; unreadable; or (with
            ``gunzip``) a damaged gzip stream or one inflating past the limit.
    """
    path = check_input(path, what=what, error=error)
    limit = max_input_bytes()
    try:
        with open(path, "rb") as stream:
            size = os.fstat(stream.fileno()).st_size
            if size > limit:
                raise _too_big(what, path, f"{size:,} bytes", limit, error)
            raw = stream.read(limit + 1)
    except OSError as exc:
        raise error(f"{what} {path}: cannot read it ({exc.strerror}); check its permissions") from None
    if len(raw) > limit:  # grew while being read
        raise _too_big(what, path, f"more than {limit:,} bytes", limit, error)
    if gunzip and raw[:2] == b"\x1f\x8b":
        return inflate_gzip(raw, path, what, limit, error)
    return raw


def read_input_text(path: str | os.PathLike[str], *, what: str = "input",
                    error: type[SysidError] = FileFormatError) -> str:
    """The UTF-8 text of a regular input file within the size limit (:func:`read_input_bytes`).

    Raises:
        FileFormatError: (or ``error``) see :func:`read_input_bytes`, or not UTF-8.
    """
    raw = read_input_bytes(path, what=what, error=error)
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise error(f"{what} {path}: not UTF-8 text (byte {exc.start}); save it as UTF-8") from None


def check_allocation(n_bytes: float, what: str, fix: str) -> None:
    """Refuse, before allocating it, an array of ``n_bytes`` above :func:`memory_budget`.

    Args:
        n_bytes: the array's size [bytes].
        what: what it is, for the message (``--rate 1e6 Hz makes 24,000,000 samples``).
        fix: what would bring it within the budget.

    Raises:
        InputError: above the budget.
    """
    budget = memory_budget()
    if not n_bytes <= budget:
        raise InputError(f"{what}: {n_bytes / 2**30:.3g} GiB, above the memory budget of {budget / 2**30:.3g} GiB; "
                         f"{fix} (or raise SYSID_MEMORY_BUDGET_BYTES)")


def inside(base: str | os.PathLike[str], path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` (relative paths taken from ``base``), symbolic links followed, lies inside
    the folder ``base``. For paths named inside an input file, which must not reach outside it."""
    try:
        root = Path(base).resolve()
        target = (Path(base) / path).resolve()
    except (OSError, RuntimeError):  # a symlink loop: not inside anything
        return False
    return target == root or root in target.parents
