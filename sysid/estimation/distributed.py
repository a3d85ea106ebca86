"""The chunk accumulation on a Dask distributed cluster (``sysid fit --scheduler``).

The unit of work does not change: :func:`sysid.estimation.accumulate.chunk_normal_equations`
of one window, a pure function of picklable arguments. This process still reads the logs
block by block (bounded memory) and cuts the same windows; each window goes to the cluster as
a task, at most ``in_flight`` at a time, and the results are added **in window order**, so the
sums are those of the local run to rounding (in practice bit for bit; a test pins 1e-12).

``scheduler`` is ``"local"`` — a :class:`distributed.LocalCluster` of ``workers`` processes on
this machine, started and stopped with the fit — or the address of a running scheduler
(``tcp://host:8786``), whose workers need sysid installed. The regressor is sent to the
workers once (scattered) instead of with every task.

Only this module imports Dask, and only when a scheduler is asked for; it is the optional
``[dask]`` extra (``pip install 'sysid[dask]'``).
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

from sysid.errors import InputError

__all__ = ["DaskExecutor", "dask_executor", "CONNECT_TIMEOUT_S"]

#: Seconds to wait for a scheduler at an address before giving up with a one-line error.
CONNECT_TIMEOUT_S: float = 10.0


def _import_distributed() -> Any:
    try:
        import distributed
    except ImportError:
        raise InputError("--scheduler needs Dask: pip install 'sysid[dask]' (dask[distributed])") from None
    return distributed


@dataclass
class DaskExecutor:
    """A Dask client as the executor of :func:`sysid.estimation.accumulate.dataset_normal_equations`.

    Attributes:
        client: the connected :class:`distributed.Client`.
        scheduler: what was asked for (``"local"`` or the address).
        address: the scheduler's address.
        threads: worker threads of the cluster when connected.
    """

    client: Any
    scheduler: str
    address: str
    threads: int
    _scattered: dict[int, Any] = field(default_factory=dict, repr=False)

    @property
    def in_flight(self) -> int:
        """Windows kept submitted at once: two per worker thread (bounded memory here)."""
        return max(2, 2 * self.threads)

    def submit(self, fn: Callable[..., Any], *args: Any) -> Any:
        """Submit ``fn(*args)`` to the cluster; returns a future with ``result()``."""
        return self.client.submit(fn, *args, pure=False)

    def share(self, value: Any) -> Any:
        """``value`` scattered to every worker once; pass the returned future instead of it."""
        key = id(value)
        if key not in self._scattered:
            self._scattered[key] = (value, self.client.scatter(value, broadcast=True))
        return self._scattered[key][1]

    def describe(self) -> dict[str, Any]:
        """JSON-friendly summary for params.json."""
        return {"backend": "dask", "scheduler": self.scheduler, "address": self.address, "threads": self.threads}


@contextlib.contextmanager
def dask_executor(scheduler: str, workers: int = 1, timeout_s: float = CONNECT_TIMEOUT_S) -> Iterator[DaskExecutor]:
    """Connect to (or, for ``"local"``, start) a Dask cluster for the duration of a fit.

    Args:
        scheduler: ``"local"`` or a scheduler address (``tcp://host:8786``).
        workers: processes of the local cluster (one thread each), at most one per usable core
            (:func:`sysid.threads.cap_workers`); must be 1 with an address.
        timeout_s: how long to wait for a scheduler at an address [s].

    Raises:
        InputError: Dask missing, a bad combination of options, or no scheduler answering.
    """
    scheduler = scheduler.strip()
    if not scheduler:
        raise InputError("--scheduler is empty; give 'local' or a Dask scheduler address such as tcp://host:8786")
    if workers < 1:
        raise InputError(f"--workers must be >= 1, got {workers}")
    if scheduler != "local" and workers != 1:
        raise InputError("--workers sizes only --scheduler local; a remote cluster has its own workers")
    distributed = _import_distributed()
    with contextlib.ExitStack() as stack:
        if scheduler == "local":
            from sysid.threads import cap_workers

            cluster = stack.enter_context(distributed.LocalCluster(n_workers=cap_workers(workers), threads_per_worker=1,
                                                                   processes=True, dashboard_address=None))
            client = stack.enter_context(distributed.Client(cluster))
        else:
            try:
                client = distributed.Client(scheduler, timeout=timeout_s)
            except (OSError, TimeoutError, ValueError) as exc:
                reason = " ".join(str(exc).split())[:160] or type(exc).__name__
                what = (f"no Dask scheduler answered within {timeout_s:g} s"
                        if isinstance(exc, TimeoutError) or "timed out" in reason.lower()
                        else f"cannot reach a Dask scheduler ({reason})")
                raise InputError(f"--scheduler {scheduler}: {what}; start one (dask scheduler) or use "
                                 "--scheduler local") from None
            stack.callback(client.close)
        info = client.scheduler_info()
        threads = sum(int(w.get("nthreads", 1)) for w in info.get("workers", {}).values()) or 1
        yield DaskExecutor(client, scheduler, str(client.scheduler.address), threads)
