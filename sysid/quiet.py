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

__all__ = ["captured_fds"]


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
