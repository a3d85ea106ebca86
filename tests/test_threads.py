"""BLAS threads capped inside the accumulation; --workers sized to cores; no pool for one window."""

from __future__ import annotations

import numpy as np
import pytest

from sysid.threads import blas_threads, resolve_workers, usable_cores


def test_blas_is_capped_inside_and_restored_after() -> None:
    threadpoolctl = pytest.importorskip("threadpoolctl")

    def blas_threads_now() -> list[int]:
        return [p["num_threads"] for p in threadpoolctl.threadpool_info() if p["user_api"] == "blas"]

    before = blas_threads_now()
    with blas_threads(1):
        assert blas_threads_now() and set(blas_threads_now()) == {1}
    assert blas_threads_now() == before


def test_overlapping_caps_from_threads_restore_the_original_count() -> None:
    """Two windows in two threads (a threaded Dask worker) leave their caps in crossed order."""
    import threading

    threadpoolctl = pytest.importorskip("threadpoolctl")

    def blas_threads_now() -> list[int]:
        return [p["num_threads"] for p in threadpoolctl.threadpool_info() if p["user_api"] == "blas"]

    before = blas_threads_now()
    a_in, b_in, a_out = threading.Event(), threading.Event(), threading.Event()

    def first() -> None:  # enters first, leaves first
        with blas_threads(1):
            a_in.set()
            b_in.wait(5)
        a_out.set()

    def second() -> None:  # enters second, leaves last
        a_in.wait(5)
        with blas_threads(1):
            b_in.set()
            a_out.wait(5)
            assert set(blas_threads_now()) == {1}  # still capped while this window runs

    threads = [threading.Thread(target=first), threading.Thread(target=second)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(10)
    assert blas_threads_now() == before


def test_workers_auto_is_the_usable_cores() -> None:
    assert resolve_workers("auto") == usable_cores() >= 1
    assert resolve_workers("3") == 3
    with pytest.raises(ValueError):
        resolve_workers(0)


def test_one_window_runs_without_a_process_pool(monkeypatch, ever6) -> None:
    from sysid.bench.data import SyntheticLog, synthetic_dataset
    from sysid.estimation import accumulate
    from sysid.regressor.regressor import Regressor
    from sysid.signals.filtering import Preprocessing

    def no_pool(*args, **kwargs):
        raise AssertionError("a process pool was started for a one-window log")

    ds = synthetic_dataset(ever6, SyntheticLog(3.0, 100.0, seed=0))
    regressor = Regressor(ever6)
    spec = Preprocessing.default_for(0.01)
    serial = accumulate.dataset_normal_equations(regressor, ds, spec, 0.01, workers=1)
    monkeypatch.setattr(accumulate, "ProcessPoolExecutor", no_pool)
    parallel = accumulate.dataset_normal_equations(regressor, ds, spec, 0.01, workers=2)
    np.testing.assert_array_equal(serial.yty, parallel.yty)  # the same window, the same sums
