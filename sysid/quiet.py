"""Silencing what C and C++ libraries print on the process's stdout and stderr.

qpOASES prints a banner on stdout, urdfdom prints parse errors on stderr: both would break
``--json`` output and the one-line error contract. :func:`captured_fds` redirects the file
descriptors themselves (not just ``sys.stdout``) and hands back what was printed.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys
import tempfile
from collections.abc import Iterator

__all__ = ["captured_fds", "log_file_kept_out"]


def _flush_c_stdio() -> None:
    """Flush C stdio buffers, so text a library printf'ed lands in the redirected file."""
    with contextlib.suppress(Exception):
        ctypes.CDLL(None).fflush(None)


@contextlib.contextmanager
def captured_fds(*fds: int) -> Iterator[list[str]]:
    """Redirect the given file descriptors (default 1 and 2) to a temporary file.

    Yields:
        A list that, after the block, holds the captured lines (stripped, non-empty).
    """
    fds = fds or (1, 2)
    lines: list[str] = []
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()
    with tempfile.TemporaryFile(mode="w+b") as sink:
        saved = {fd: os.dup(fd) for fd in fds}
        for fd in fds:
            os.dup2(sink.fileno(), fd)
        try:
            yield lines
        finally:
            _flush_c_stdio()
            for fd, copy in saved.items():
                os.dup2(copy, fd)
                os.close(copy)
            sink.seek(0)
            text = sink.read().decode("utf-8", "replace")
            lines.extend(line.strip() for line in text.splitlines() if line.strip())


@contextlib.contextmanager
def log_file_kept_out(name: str = "MUJOCO_LOG.TXT") -> Iterator[list[str]]:
    """Keep a library's log file (MuJoCo writes ``MUJOCO_LOG.TXT`` into the working directory on
    a warning) out of the user's folder: what the block appended is taken back out and handed over
    as lines in the yielded list; the file is removed if the block created it, else cut back to
    its size before. sysid writes nothing it was not asked to write.
    """
    path = os.path.join(os.getcwd(), name)
    try:
        before = os.path.getsize(path)
    except OSError:
        before = None
    lines: list[str] = []
    try:
        yield lines
    finally:
        with contextlib.suppress(OSError):
            size = os.path.getsize(path)
            if before is None or size > before:
                with open(path, "rb") as stream:
                    stream.seek(before or 0)
                    lines.extend(line.strip() for line in stream.read(1 << 16).decode(errors="replace").splitlines()
                                 if line.strip())
                if before is None:
                    os.unlink(path)
                else:
                    os.truncate(path, before)
