"""`sysid fit --scheduler`: the chunk accumulation on a Dask cluster gives the local result.

Skipped when the optional ``[dask]`` extra (dask[distributed]) is not installed. The cluster is
a LocalCluster in this process (threads, TCP so that a CLI subprocess can reach it too).
"""

from __future__ import annotations

import json
import socket
import subprocess
import sys

import numpy as np
import pytest

distributed = pytest.importorskip("distributed")

from sysid.dataset import write_dataset  # noqa: E402
from sysid.errors import InputError  # noqa: E402
from sysid.estimation import FitSettings, dataset_normal_equations, identify  # noqa: E402
from sysid.estimation.distributed import dask_executor  # noqa: E402
from sysid.regressor import Regressor  # noqa: E402
from sysid.signals import Preprocessing  # noqa: E402

from tests.helpers import synthetic_dataset  # noqa: E402

REL = 1e-12  # the bound; results are added in window order, so they agree bit for bit in practice


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False, protocol="tcp://",
                                  dashboard_address=None) as c:
        yield c


@pytest.fixture(scope="module")
def logs(tmp_path_factory, ever6):
    folder = tmp_path_factory.mktemp("dask_logs")
    reg = Regressor(ever6)
    for seed in (1, 2):
        write_dataset(synthetic_dataset(ever6, reg.nominal(), seconds=20.0, seed=seed), folder / f"run{seed}.mcap")
    return folder


def _close(a: np.ndarray, b: np.ndarray) -> None:
    np.testing.assert_allclose(a, b, rtol=0, atol=REL * max(float(np.max(np.abs(b))), 1e-300))


def test_window_sums_equal_the_local_ones(cluster, ever6):
    reg = Regressor(ever6)
    ds = synthetic_dataset(ever6, reg.nominal(), seconds=30.0, seed=3)
    spec = Preprocessing.default_for(0.01)
    local = dataset_normal_equations(reg, ds, spec, 0.01, chunk=400)
    with dask_executor(cluster.scheduler_address) as executor:
        remote = dataset_normal_equations(reg, ds, spec, 0.01, chunk=400, executor=executor)
        assert executor.threads == 2 and executor.in_flight == 4
    assert remote.n_samples == local.n_samples
    for name in ("yty", "ytt", "ttt", "yty_raw", "ytt_raw", "ttt_raw", "sum_raw"):
        _close(getattr(remote, name), getattr(local, name))


def test_fit_of_a_folder_on_the_cluster_equals_the_local_fit(cluster, ever6, logs):
    local, extra_local = identify(ever6, [logs], settings=FitSettings(chunk=500))
    remote, extra = identify(ever6, [logs], settings=FitSettings(chunk=500, scheduler=cluster.scheduler_address))
    _close(remote.problem.H, local.problem.H)
    _close(remote.phi, local.phi)
    assert extra["accumulation"]["backend"] == "dask" and extra_local["accumulation"]["backend"] == "local"
    assert [i["sha256"] for i in extra["inputs"]] == [i["sha256"] for i in extra_local["inputs"]]


def test_cli_scheduler_flag(cluster, logs, tmp_path):
    out = tmp_path / "params.json"
    result = subprocess.run([sys.executable, "-m", "sysid_cli.app", "fit", "ever6", str(logs), "-o", str(out),
                             "--scheduler", cluster.scheduler_address, "--json"], capture_output=True, text=True,
                            timeout=300)
    assert result.returncode == 0, result.stderr
    assert json.loads(out.read_text())["fit"]["accumulation"]["scheduler"] == cluster.scheduler_address


def test_unreachable_scheduler_is_a_one_line_input_error():
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with pytest.raises(InputError) as info:
        with dask_executor(f"tcp://127.0.0.1:{port}", timeout_s=1.0):
            pass
    message = str(info.value)
    assert "\n" not in message and f"127.0.0.1:{port}" in message and "--scheduler local" in message


def test_bad_option_combinations():
    with pytest.raises(InputError, match="--workers sizes only --scheduler local"):
        with dask_executor("tcp://127.0.0.1:8786", workers=2):
            pass
    with pytest.raises(InputError, match="empty"):
        with dask_executor(" "):
            pass


def test_missing_dask_says_which_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    with pytest.raises(InputError, match=r"sysid\[dask\]"):
        with dask_executor("local"):
            pass


def test_a_local_cluster_starts_at_most_one_worker_per_usable_core(monkeypatch):
    """``--scheduler local --workers 1000`` started ~1000 Dask workers (out of memory); now the usable cores."""
    from sysid.estimation import distributed as module
    from sysid.threads import usable_cores

    started = {}

    class Cluster:  # stands in for distributed.LocalCluster: records its size, starts nothing
        def __init__(self, n_workers, **kwargs):
            started["n_workers"] = n_workers

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return None

    class Client:
        def __init__(self, cluster):
            self.scheduler = type("S", (), {"address": "inproc://fake"})()

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return None

        def scheduler_info(self):
            return {"workers": {}}

    fake = type("distributed", (), {"LocalCluster": Cluster, "Client": Client})
    monkeypatch.setattr(module, "_import_distributed", lambda: fake)
    with dask_executor("local", workers=1000):
        pass
    assert started["n_workers"] == usable_cores()
