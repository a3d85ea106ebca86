"""BLAS threads capped inside the accumulation; --workers sized to cores; no pool for one window."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from sysid.threads import blas_threads, resolve_workers, usable_cores


def test_blas_is_capped_inside_and_restored_after(monkeypatch) -> None:
    threadpoolctl = pytest.importorskip("threadpoolctl")
    for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):  # as for a library user
        monkeypatch.delenv(name, raising=False)

    def blas_threads_now() -> list[int]:
        return [p["num_threads"] for p in threadpoolctl.threadpool_info() if p["user_api"] == "blas"]

    with threadpoolctl.threadpool_limits(2, user_api="blas"):  # the suite runs at one thread (conftest)
        before = blas_threads_now()
        assert set(before) == {2}
        with blas_threads(1):
            assert blas_threads_now() and set(blas_threads_now()) == {1}
        assert blas_threads_now() == before


def test_an_environment_that_pins_one_thread_needs_no_cap(monkeypatch) -> None:
    """The CLI starts numpy with one BLAS thread (OPENBLAS/OMP/MKL_NUM_THREADS=1): blas_threads
    then leaves threadpoolctl alone (30-40 ms of import and library scan per process); a
    variable asking for more threads brings the cap back."""
    threadpoolctl = pytest.importorskip("threadpoolctl")
    calls = []
    real = threadpoolctl.threadpool_limits
    monkeypatch.setattr(threadpoolctl, "threadpool_limits", lambda *a, **k: calls.append(a) or real(*a, **k))
    for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        monkeypatch.setenv(name, "1")
    with blas_threads(1):
        pass
    assert calls == []
    monkeypatch.setenv("MKL_NUM_THREADS", "4")
    with blas_threads(1):
        pass
    assert len(calls) == 1
    monkeypatch.delenv("MKL_NUM_THREADS")  # MKL then reads OMP_NUM_THREADS, which says 1
    with blas_threads(1):
        pass
    assert len(calls) == 1


@pytest.mark.xfail(strict=False, reason=(
    "found 2026-12-15: a cap entered from a non-main thread does not show in threadpool_info on "
    "this OpenBLAS (scipy_openblas64 0.3.31: inside the thread it reads 2); the assertion used to "
    "run inside the thread, where pytest only warns, so the test passed without checking it"))
def test_overlapping_caps_from_threads_restore_the_original_count(monkeypatch) -> None:
    """Two windows in two threads (a threaded Dask worker) leave their caps in crossed order."""
    import threading

    threadpoolctl = pytest.importorskip("threadpoolctl")
    for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):  # the threadpoolctl path
        monkeypatch.delenv(name, raising=False)

    def blas_threads_now() -> list[int]:
        return [p["num_threads"] for p in threadpoolctl.threadpool_info() if p["user_api"] == "blas"]

    outer = threadpoolctl.threadpool_limits(2, user_api="blas")  # the suite runs at one thread (conftest)
    before = blas_threads_now()
    a_in, b_in, a_out = threading.Event(), threading.Event(), threading.Event()
    seen: list[set[int]] = []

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
            seen.append(set(blas_threads_now()))  # checked below, in the test's own thread

    threads = [threading.Thread(target=first), threading.Thread(target=second)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(10)
    after = blas_threads_now()
    outer.restore_original_limits()
    assert after == before
    assert seen == [{1}]  # still capped while the second window runs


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
    import concurrent.futures  # accumulate imports the pool class from it when it starts one

    monkeypatch.setattr(concurrent.futures, "ProcessPoolExecutor", no_pool)
    parallel = accumulate.dataset_normal_equations(regressor, ds, spec, 0.01, workers=2)
    np.testing.assert_array_equal(serial.yty, parallel.yty)  # the same window, the same sums


@pytest.mark.parametrize("user", [None, "2"])
def test_the_cli_defaults_blas_to_one_thread_unless_the_user_says(user) -> None:
    """sysid.threads.one_blas_thread_by_default, in a fresh interpreter (before numpy loads)."""
    import os
    import subprocess
    import sys

    pytest.importorskip("threadpoolctl")
    env = {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")}
    if user is not None:
        env["OPENBLAS_NUM_THREADS"] = user
    code = ("from sysid.threads import one_blas_thread_by_default as f; took = f(); import numpy, threadpoolctl; "
            "print(took, sorted({p['num_threads'] for p in threadpoolctl.threadpool_info() if p['user_api'] == 'blas'}))")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split(None, 1) == ["True", "[1]\n" if user is None else "[2]\n"]


def _pid_and_square(x: int) -> tuple[int, int, bool]:
    import os

    return os.getpid(), x * x, _CHILD_FLAG.get("set", False)


_CHILD_FLAG: dict = {}


def test_fork_map_runs_closures_in_children_and_here_in_order() -> None:
    import multiprocessing as mp
    import os
    import time

    from sysid.threads import fork_map

    offset = 7  # a closure: forked children inherit it, nothing but the result is pickled

    def slow(x: int):
        time.sleep(0.05)  # long enough that both processes take items
        return (*_pid_and_square(x)[:2], offset, _CHILD_FLAG.get("set", False))

    out = fork_map(slow, range(6), 2, in_child=lambda: _CHILD_FLAG.update(set=True))
    assert [r[1] for r in out] == [0, 1, 4, 9, 16, 25] and all(r[2] == offset for r in out)
    if "fork" in mp.get_all_start_methods():
        here = [r for r in out if r[0] == os.getpid()]
        there = [r for r in out if r[0] != os.getpid()]
        assert here and there  # this process took its share, the child its own
        assert not any(r[3] for r in here) and all(r[3] for r in there)  # only the child was initialised
    assert not _CHILD_FLAG  # the initialiser ran in the children only
    # one worker or one item: in this process, in order, no initialiser
    assert [r[0] for r in fork_map(_pid_and_square, range(3), 1)] == [os.getpid()] * 3
    assert fork_map(_pid_and_square, [4], 2)[0][:2] == (os.getpid(), 16)


def test_fork_map_raises_a_childs_error_here() -> None:
    from sysid.errors import InputError
    from sysid.threads import fork_map

    def bad(x: int) -> int:
        if x == 2:
            raise InputError("item 2 is bad")
        return x

    with pytest.raises(InputError, match="item 2 is bad"):
        fork_map(bad, range(4), 2)


def test_a_spare_keeps_the_maps_worker_for_one_call_whose_argument_the_results_decide() -> None:
    """The call runs in the child that took items (its pid among theirs), with what the map's results
    decided; its error is raised here; unused, the worker is ended on leaving; with one worker, or
    when an item failed, the call runs here at result()."""
    import multiprocessing as mp
    import os
    import time

    from sysid.errors import InputError
    from sysid.threads import Spare, fork_map

    here = os.getpid()

    def slow(x: int) -> tuple[int, int]:
        time.sleep(0.05)  # long enough that both processes take items
        return os.getpid(), x * x

    def later(arg):
        if arg == "fail":
            raise InputError("the later call failed")
        return os.getpid(), arg

    with Spare(later) as spare:
        out = fork_map(slow, range(6), 2, spare=spare)
        best = max(x for _, x in out)
        forks = "fork" in mp.get_all_start_methods()
        assert spare.forked == forks
        with spare.start(best) as call:
            pid, got = call.result()
        assert got == 25 and not spare.forked
        if forks:  # the child that took items made the call
            assert pid != here and pid in {p for p, _ in out}
    with Spare(later) as spare:
        fork_map(slow, range(4), 2, spare=spare)
        process = spare._process
        with pytest.raises(InputError, match="later call failed"), spare.start("fail") as call:
            call.result()
    with Spare(later) as spare:  # never started: ended on leaving
        fork_map(slow, range(4), 2, spare=spare)
        process = spare._process
    assert process is None or not process.is_alive()
    with Spare(later) as spare:  # one worker: nothing forked, the call deferred to this process
        fork_map(slow, range(3), 1, spare=spare)
        assert not spare.forked and spare.start(3).result() == (here, 3)

    def bad(x: int) -> int:
        if x == 2:
            raise InputError("item 2 is bad")
        return x

    with Spare(later) as spare:
        with pytest.raises(InputError, match="item 2"):
            fork_map(bad, range(4), 2, spare=spare)
        assert not spare.forked  # a failed map keeps no worker


def test_fork_background_runs_a_closure_beside_the_caller_and_raises_its_error() -> None:
    import os

    from sysid.errors import InputError
    from sysid.threads import fork_background

    here = os.getpid()
    data = np.arange(5.0)

    def work():
        return os.getpid(), float(data.sum())  # a closure over this process's array

    with fork_background(work, workers=2) as later:
        pid, total = later.result()
    assert total == 10.0 and pid != here  # computed in another process
    assert fork_background(work, workers=1).result() == (here, 10.0)  # deferred, in this process

    def fails():
        raise InputError("val.csv: joints ['j7'] are missing; choose --joints among the dataset's")

    with pytest.raises(InputError, match="j7"), fork_background(fails, workers=2) as later:
        later.result()


def test_worker_counts_are_capped_at_the_usable_cores() -> None:
    from sysid.threads import cap_workers

    assert cap_workers(1000) == usable_cores()  # --workers 1000, on every path (Dask's local cluster too)
    assert cap_workers(1) == 1 and cap_workers(0) == 1


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux's")
def test_forked_workers_die_with_their_parent(tmp_path) -> None:
    """The parent killed (SIGKILL: no clean-up of its own) while its children work: they end too."""
    import os
    import signal
    import subprocess
    import time

    pids = tmp_path / "pids"
    script = (
        "import os, sys, time\n"
        "from sysid.threads import fork_background, fork_map\n"
        f"out = open({str(pids)!r}, 'a')\n"
        "def work(x):\n"
        "    out.write(f'{os.getpid()}\\n'); out.flush(); time.sleep(60); return x\n"
        "later = fork_background(lambda: work(-1), 2)\n"
        "fork_map(work, range(4), 2)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", script])
    deadline = time.monotonic() + 20
    while (not pids.exists() or len(set(pids.read_text().split())) < 3) and time.monotonic() < deadline:
        time.sleep(0.05)  # the parent, its fork_map child and the background child are all working
    children = {int(p) for p in pids.read_text().split()} - {proc.pid}
    assert len(children) == 2
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    deadline = time.monotonic() + 5

    def alive(pid: int) -> bool:
        try:
            return open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()[0] != "Z"
        except OSError:
            return False

    while any(alive(p) for p in children) and time.monotonic() < deadline:
        time.sleep(0.05)
    left = [p for p in children if alive(p)]
    for pid in left:
        os.kill(pid, signal.SIGKILL)
    assert not left, f"workers {left} outlived their parent"
