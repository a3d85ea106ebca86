"""Threads that fit the machine: BLAS capped inside the hot loops, worker counts sized to cores.

The accumulation runs one window per process; a multi-threaded BLAS inside each (OpenBLAS
starts one thread per core) over-subscribes the machine as soon as several processes, or
other jobs, share it: the issue measured accumulation 3-10x slower under load. The window
work therefore runs with the BLAS pools capped at one thread (:func:`blas_threads`, through
``threadpoolctl``, which reaches the BLAS numpy and scipy actually loaded; not needed where the
environment started them at one thread, as the CLI does), and parallelism comes from
processes, at most one per usable core (:func:`usable_cores`, every worker count through
:func:`cap_workers`).

Forked workers die with the process that forked them: each sets ``PR_SET_PDEATHSIG`` (Linux)
and checks its parent is still the one that forked it, closes the pipe ends of its siblings
(a sibling holding another worker's read end kept that worker blocked in a write after the
parent was killed), and restores the default SIGTERM action. When the parent stops on an error
or a signal, its workers are ended at once rather than waited for.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
from collections.abc import Callable, Iterable, Iterator

__all__ = ["BLAS_ENV", "Background", "Spare", "blas_threads", "cap_workers", "die_with_parent", "fork_background",
           "fork_map", "one_blas_thread_by_default", "resolve_workers", "usable_cores"]

#: The variables that size the BLAS/OpenMP pools numpy and scipy start when they load.
BLAS_ENV = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def one_blas_thread_by_default() -> bool:
    """Before numpy loads, default its BLAS to one thread per process (a user's setting wins).

    sysid's matrices are small (a regressor of a few thousand rows × a few hundred columns): one
    thread is as fast on a quiet machine, and a second one spinning on a shared machine is
    ruinous — scipy's pivoted QR of a 2400 × 168 matrix took 0.23 s with one OpenBLAS thread
    and 4.2 s with two at load 10 on the 2-core machine. The CLI calls this first thing; a
    library user keeps numpy's own default.

    Returns:
        Whether it took effect (False once numpy is imported: its pools are already sized).
    """
    import sys

    if "numpy" in sys.modules:
        return False
    for name in BLAS_ENV:
        os.environ.setdefault(name, "1")
    return True


def usable_cores() -> int:
    """Cores this process may run on (its CPU affinity, else the CPU count), at least 1."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return max(1, os.cpu_count() or 1)


def cap_workers(workers: int) -> int:
    """A worker-process count at most :func:`usable_cores` (and at least 1): every path that
    starts processes (forked workers, a local Dask cluster, the excitation starts) goes through it.

    More processes than cores only contend for them, and each costs its memory: a local Dask
    cluster of 1000 workers ran the machine out of memory before it started.
    """
    return max(1, min(int(workers), usable_cores()))


_PR_SET_PDEATHSIG = 1


def die_with_parent(parent_pid: int) -> None:
    """In a forked child: be killed (SIGKILL) when the thread that forked it ends, and end now if
    ``parent_pid`` is already gone (it died between the fork and this call). Linux only; elsewhere
    the child relies on its pipe to the parent closing.
    """
    import sys

    if sys.platform.startswith("linux"):
        import ctypes

        with contextlib.suppress(OSError, AttributeError):
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    if os.getppid() != parent_pid:
        os._exit(1)


def _as_worker(parent_pid: int, others: list) -> None:
    """What every forked worker does first: die with its parent, drop the pipe ends it inherited
    from its siblings, and leave SIGTERM at its default (the CLI's handler is the parent's)."""
    die_with_parent(parent_pid)
    for conn in others:
        with contextlib.suppress(OSError):
            conn.close()
    with contextlib.suppress(ValueError):  # not the main thread of the child: nothing to reset
        signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _end(process, wait_s: float) -> None:
    """Join ``process`` for ``wait_s`` seconds, then kill it; it is gone after."""
    process.join(timeout=wait_s)
    if process.is_alive():
        process.kill()
        process.join()


def resolve_workers(workers: int | str) -> int:
    """``auto`` -> :func:`usable_cores`; an integer >= 1 as it is (the user's choice).

    Raises:
        ValueError: neither ``auto`` nor an integer >= 1 (the caller names the flag).
    """
    if isinstance(workers, str):
        if workers.strip().lower() == "auto":
            return usable_cores()
        workers = int(workers)
    if workers < 1:
        raise ValueError(f"expected 'auto' or an integer >= 1, got {workers}")
    return int(workers)


def _env_pins_one_thread() -> bool:
    """Whether the environment sizes OpenBLAS's and MKL's pools at one thread (each reads its own
    variable, else ``OMP_NUM_THREADS``), as :func:`one_blas_thread_by_default` leaves it for the CLI.

    The pools are sized when numpy loads, so a value changed later does not count; a process that
    sets these after importing numpy is capped as if they were unset only if it also unsets them.
    Importing ``threadpoolctl`` and its first scan of the loaded libraries cost 30-40 ms, in each
    forked worker too: 8 % of a whole 30 s CSV fit, for a cap that changes nothing here.
    """
    omp = os.environ.get("OMP_NUM_THREADS")
    return all(os.environ.get(name, omp) == "1" for name in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"))


_cap_lock = threading.Lock()
_cap_state: dict = {"depth": 0, "limits": None}


@contextlib.contextmanager
def blas_threads(n: int = 1) -> Iterator[None]:
    """Cap the BLAS thread pools of this process at ``n`` threads for the block (restored after).

    The cap is process-wide, and windows may run in several threads at once (a threaded Dask
    worker): the first block to enter sets it and the last to leave restores it. Nested
    ``threadpool_limits`` contexts left in another order than they were entered restored the
    wrong value and left the process at one BLAS thread after the fit.
    """
    if n == 1 and _env_pins_one_thread():  # the pools started at one thread: nothing to cap
        yield
        return
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # not installed: nothing to cap with (the runtime dependency is declared)
        yield
        return
    with _cap_lock:
        if _cap_state["depth"] == 0:
            _cap_state["limits"] = threadpool_limits(limits=n, user_api="blas")
        _cap_state["depth"] += 1
    try:
        yield
    finally:
        with _cap_lock:
            _cap_state["depth"] -= 1
            if _cap_state["depth"] == 0:
                _cap_state["limits"].restore_original_limits()
                _cap_state["limits"] = None


def _take_items(fn: Callable, items: list, counter) -> list[tuple[int, bool, object]]:
    """Items taken one at a time from the shared counter until none is left: [(index, ok, result or error)]."""
    out = []
    while True:
        with counter.get_lock():
            k = counter.value
            counter.value = k + 1
        if k >= len(items):
            return out
        try:
            out.append((k, True, fn(items[k])))
        except Exception as exc:  # handed to the caller, which raises it; the others stop taking items
            with counter.get_lock():
                counter.value = len(items)
            out.append((k, False, exc))
            return out


def _child_loop(fn: Callable, items: list, counter, conn, in_child: Callable[[], None] | None,
                parent_pid: int, others: list, later: Callable | None = None) -> None:
    try:
        _as_worker(parent_pid, others)
        if in_child is not None:
            in_child()
        conn.send(_take_items(fn, items, counter))
    except BaseException as exc:  # the initialiser, or a result that does not pickle
        conn.send([(-1, False, exc)])
        later = None
    try:
        if later is not None:  # kept as a Spare: one more call, when the parent sends its argument
            arg = conn.recv()
            try:
                conn.send((True, later(arg)))
            except BaseException as exc:  # raised by result() in the parent
                conn.send((False, exc))
    except (EOFError, OSError):  # closed unused: nothing to do
        pass
    finally:
        conn.close()


def fork_map(fn: Callable, items: Iterable, workers: int, in_child: Callable[[], None] | None = None,
             spare: Spare | None = None) -> list:
    """``[fn(x) for x in items]`` over ``workers`` processes, this one among them, where the platform forks.

    ``workers - 1`` children are forked; they and this process take the items one at a time
    from a shared counter until none is left, so the load balances itself and this process,
    whose heap and caches are warm, does its share (``workers`` is capped at the usable cores) (a forked child's first items cost up to
    twice its later ones: its new pages fault in). ``fn`` may be a closure: children inherit
    it (nothing is pickled but the results), and a fork costs milliseconds where a spawned
    interpreter re-imports sysid (0.7 s). One item, one worker or no ``fork`` (Windows,
    macOS's default) runs in this process, in order. The order of the results is the items',
    whoever computed each; an exception in any is raised here. ``in_child`` runs first in each
    child (e.g. to silence progress lines this process prints). With ``spare``, the first child is
    not ended after its items but handed to it (:class:`Spare`) for one later call.
    """
    import multiprocessing as mp

    items = list(items)
    workers = cap_workers(workers)
    if workers <= 1 or len(items) <= 1 or "fork" not in mp.get_all_start_methods():
        return [fn(x) for x in items]
    import gc

    ctx = mp.get_context("fork")
    counter = ctx.Value("l", 0)
    children = []
    parent_pid = os.getpid()
    finished = False
    # while the children live, no collection (theirs or this process's) writes to the objects they
    # share: every page written on either side is copied (copy-on-write)
    gc.freeze()
    try:
        for k in range(min(workers, len(items)) - 1):
            kept = spare is not None and k == 0
            receive, send = ctx.Pipe(duplex=kept)
            others = [r for _, r in children] + [receive]  # its own copy of this end too: a kept child reads
            child = ctx.Process(target=_child_loop, daemon=True,
                                args=(fn, items, counter, send, in_child, parent_pid, others,
                                      spare.call if kept else None))  # type: ignore[union-attr]
            child.start()
            send.close()
            children.append((child, receive))
        done = _take_items(fn, items, counter)
        for child, receive in children:
            try:
                done += receive.recv()
            except EOFError:
                child.join()
                raise RuntimeError(f"a forked worker died (exit code {child.exitcode}) before returning its "
                                   "results") from None
        finished = True
    finally:  # normally every child has sent and is ending; after an error or a signal here, none is
        if finished and spare is not None and children and all(ok for _, ok, _ in done):
            spare._keep(*children.pop(0))
        for child, receive in children:  # left behind, and none is waited for
            receive.close()
            _end(child, 5.0 if finished else 0.0)
        gc.unfreeze()
    failed = [(k, value) for k, ok, value in done if not ok]
    if failed:
        raise min(failed, key=lambda kv: kv[0])[1]  # the first item's error (a child's start-up: -1)
    results = dict((k, value) for k, ok, value in done)
    return [results[k] for k in range(len(items))]


def _background_main(fn: Callable[[], object], conn, in_child: Callable[[], None] | None, parent_pid: int) -> None:
    try:
        _as_worker(parent_pid, [])
        if in_child is not None:
            in_child()
        conn.send((True, fn()))
    except BaseException as exc:  # raised by result() in the parent
        conn.send((False, exc))
    finally:
        conn.close()


class Background:
    """A call running in a forked process (:func:`fork_background`), or deferred to :meth:`result`."""

    def __init__(self, fn: Callable, process=None, conn=None) -> None:
        self._fn, self._process, self._conn = fn, process, conn

    def result(self):
        """The call's return value (its exception raised here); the process is gone after."""
        if self._process is None:
            return self._fn()
        received = False
        try:
            ok, value = self._conn.recv()
            received = True
        except EOFError:
            self._process.join()
            raise RuntimeError(f"the forked worker died (exit code {self._process.exitcode}) before returning "
                               "its result") from None
        finally:
            self.close(wait_s=5.0 if received else 0.0)
        if not ok:
            raise value
        return value

    def close(self, wait_s: float = 0.0) -> None:
        """End the process, finished or not, waiting ``wait_s`` seconds for it to end by itself
        (nothing happens for a deferred call)."""
        if self._process is not None:
            self._conn.close()
            _end(self._process, wait_s)
            self._process = None

    def __enter__(self) -> Background:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def fork_background(fn: Callable[[], object], workers: int, in_child: Callable[[], None] | None = None) -> Background:
    """``fn()`` in a forked process while this one goes on (e.g. the validation pass beside the
    fit), where the platform forks and ``workers`` > 1; else deferred to ``result()``, in this
    process. ``fn`` may be a closure (the child inherits it; only the result is pickled). The
    child is not a daemon: ``fn`` may start worker processes of its own (a long validation
    file's windows).
    """
    import multiprocessing as mp

    if workers <= 1 or "fork" not in mp.get_all_start_methods():
        return Background(fn)
    ctx = mp.get_context("fork")
    receive, send = ctx.Pipe(duplex=False)
    process = ctx.Process(target=_background_main, args=(fn, send, in_child, os.getpid()))
    process.start()
    send.close()
    return Background(fn, process, receive)


class Spare:
    """A :func:`fork_map` worker kept, its items done, for one more call ``fn(arg)`` whose argument
    the map's results decide (e.g. the fit's pass at the options the candidates chose).

    A worker's first pass over new memory faults every page in (a 12 s, 1 kHz, 12-joint fit's pass:
    116 ms in a new fork against 80 ms in a worker that has made passes); the kept one has made
    them. ``fn`` is given before the map forks (the child inherits it). Where no child was forked
    (one worker, one item, no ``fork``) or a map's item failed, :meth:`start` defers the call to
    ``result()``, in this process. A context manager: the worker is ended on leaving, if unused.
    """

    def __init__(self, fn: Callable[[object], object]) -> None:
        self.call = fn
        self._process, self._conn = None, None

    @property
    def forked(self) -> bool:
        """Whether a worker is kept for the call."""
        return self._process is not None

    def _keep(self, process, conn) -> None:
        self.close()
        self._process, self._conn = process, conn

    def start(self, arg: object) -> Background:
        """``fn(arg)`` in the kept worker (its result from the returned :class:`Background`), else deferred."""
        if self._process is None:
            return Background(lambda: self.call(arg))
        process, conn = self._process, self._conn
        self._process, self._conn = None, None
        try:
            conn.send(arg)
        except OSError:  # the worker is gone: its death is said by result()
            pass
        return Background(lambda: self.call(arg), process, conn)

    def close(self) -> None:
        """End the kept worker, unused (it leaves on its pipe's end)."""
        if self._process is not None:
            self._conn.close()
            _end(self._process, 5.0)
            self._process, self._conn = None, None

    def __enter__(self) -> Spare:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
