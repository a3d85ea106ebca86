"""The cut-off candidates' passes and the validation pass in forked workers (``workers`` > 1):
the same fit as one after the other."""

from __future__ import annotations

import numpy as np

from sysid.dataset import write_dataset
from sysid.estimation import FitOptions, FitSettings, identify
from sysid.regressor import Regressor

from tests.helpers import synthetic_dataset


def test_candidates_in_forked_workers_give_the_same_fit(ever6, short_log, tmp_path):
    """Every cut-off candidate runs in a worker (the files' statistics read in the parent), the
    validation pass beside the fit: the same scores, warnings, parameters and validation, bit for bit."""
    val = tmp_path / "val.mcap"
    write_dataset(synthetic_dataset(ever6, Regressor(ever6).nominal(), seconds=8.0, seed=9), val)
    one, extra_one = identify(ever6, [short_log], [val], FitSettings(options=FitOptions(consistency="none"), workers=1))
    two, extra_two = identify(ever6, [short_log], [val], FitSettings(options=FitOptions(consistency="none"), workers=2))
    assert extra_one["selection"] == extra_two["selection"]
    assert extra_one["validation_inputs"] == extra_two["validation_inputs"]
    assert one.warnings == two.warnings  # the data diagnostics: the same statistics either way
    assert np.array_equal(one.phi, two.phi)
    (_, m1), (_, m2) = one.validation[0], two.validation[0]
    assert m1.rmse_total == m2.rmse_total and np.array_equal(m1.rmse_per_joint, m2.rmse_per_joint)


def test_a_long_validation_file_beside_the_fit_may_start_its_own_workers(ever6, tmp_path, monkeypatch):
    """The validation pass runs in a forked process that is not a daemon: a long validation file
    (here: longer than a block shrunk to 1000 samples) spreads its windows over worker processes
    from there, and gives what the serial fit gives."""
    import sysid.estimation.passes as passes

    monkeypatch.setattr(passes, "BLOCK_SAMPLES", 1000)
    train, val = tmp_path / "train.mcap", tmp_path / "val.mcap"
    write_dataset(synthetic_dataset(ever6, Regressor(ever6).nominal(), seconds=9.0, seed=4), train)  # one block
    write_dataset(synthetic_dataset(ever6, Regressor(ever6).nominal(), seconds=25.0, seed=9), val)  # three
    settings = FitSettings(options=FitOptions(consistency="none"), chunk=600)
    one, _ = identify(ever6, [train], [val], FitSettings(**{**settings.__dict__, "workers": 1}))
    two, _ = identify(ever6, [train], [val], FitSettings(**{**settings.__dict__, "workers": 2}))
    (_, m1), (_, m2) = one.validation[0], two.validation[0]
    assert m1.n_samples == m2.n_samples > 2000
    assert m1.rmse_total == m2.rmse_total


def test_workers_never_outnumber_the_usable_cores(ever6, tmp_path, monkeypatch):
    """``--workers 64`` on a machine with 2 usable cores: the candidates' forked workers, the delay
    bracket's and the fit pass's process pool are all capped at 2 (a long log's pass starts a pool)."""
    import concurrent.futures

    import sysid.estimation.passes as passes
    import sysid.threads as threads

    monkeypatch.setattr(passes, "BLOCK_SAMPLES", 400)  # the 9 s log is "long": its fit pass starts a pool
    monkeypatch.setattr(threads, "usable_cores", lambda: 2)
    asked: dict[str, list[int]] = {"fork_map": [], "pool": []}
    real_fork_map, real_pool = threads.fork_map, concurrent.futures.ProcessPoolExecutor

    def fork_map(fn, items, workers, in_child=None, spare=None):
        asked["fork_map"].append(workers)
        return real_fork_map(fn, items, workers, in_child, spare)

    def pool(max_workers=None, **kwargs):
        asked["pool"].append(max_workers)
        return real_pool(max_workers=max_workers, **kwargs)

    monkeypatch.setattr(threads, "fork_map", fork_map)
    monkeypatch.setattr(concurrent.futures, "ProcessPoolExecutor", pool)
    train = tmp_path / "train.mcap"
    write_dataset(synthetic_dataset(ever6, Regressor(ever6).nominal(), seconds=9.0, seed=4), train)
    identify(ever6, [train], [], FitSettings(options=FitOptions(consistency="none"), chunk=300, workers=64))
    # the cut-off candidates' workers, then the delay bracket's (the fit pass's pool runs after it)
    assert asked["fork_map"] == [2, 2] and asked["pool"] == [2]


def test_the_fit_pass_runs_beside_the_delay_choice_and_is_dropped_when_a_delay_is_kept(ever6, tmp_path,
                                                                                         monkeypatch):
    """``--delay auto`` with two workers: the fit's pass at no delay starts in a forked worker before the
    delay's choice. Where no delay is kept its sums are the fit's; where one is, the worker is ended
    unused and the parent makes the delayed pass. Either way the same fit as one process makes."""
    import sysid.threads as threads
    from tests.estimation.test_delay_choice import DELAY, _log

    started: list[object] = []  # the forked ones (a call with one worker is deferred, in this process)
    real = threads.fork_background

    def recording(fn, workers, in_child=None):
        background = real(fn, workers, in_child)
        if background._process is not None and "Decoding" not in fn.__qualname__:  # not the files' decoding
            started.append(background)
        return background

    monkeypatch.setattr(threads, "fork_background", recording)
    settings = FitSettings(options=FitOptions(consistency="none"), cutoff_hz=20.0, prior=0.0)
    for delay, kept in ((0.0, False), (DELAY, True)):
        path = _log(ever6, tmp_path, delay)
        started.clear()
        one, extra_one = identify(ever6, [path], [], FitSettings(**{**settings.__dict__, "workers": 1}))
        assert not started  # one process: nothing forked
        two, extra_two = identify(ever6, [path], [], FitSettings(**{**settings.__dict__, "workers": 2}))
        assert len(started) == 1 and started[0]._process is None  # forked, and gone after
        assert (extra_two["delay"]["delay_s"] != 0.0) is kept
        assert extra_one["delay"] == extra_two["delay"] and extra_one["inputs"] == extra_two["inputs"]
        assert np.array_equal(one.phi, two.phi)


def test_with_candidates_the_fit_pass_beside_the_delay_runs_in_their_kept_worker(ever6, tmp_path, monkeypatch):
    """Cut-off chosen (its candidates in two processes) and ``--delay auto``: the fit's pass at no delay
    runs in the candidates' worker, kept for it (:class:`sysid.threads.Spare`), not in a new fork; the
    same fit as one process makes, whether no delay is kept (its sums used) or one is (ended unused)."""
    import os

    import sysid.threads as threads
    from tests.estimation.test_delay_choice import DELAY, _log

    forked: list[object] = []
    started: list[int] = []  # the pid each kept worker's call ran in
    real_background, real_start = threads.fork_background, threads.Spare.start

    def background(fn, workers, in_child=None):
        made = real_background(fn, workers, in_child)
        if made._process is not None and "Decoding" not in fn.__qualname__:  # not the files' decoding
            forked.append(made)
        return made

    def start(self, arg):
        started.append(self._process.pid if self._process is not None else os.getpid())
        return real_start(self, arg)

    monkeypatch.setattr(threads, "fork_background", background)
    monkeypatch.setattr(threads.Spare, "start", start)
    settings = FitSettings(options=FitOptions(consistency="none"), prior=0.0)  # cut-off auto
    for delay, kept in ((0.0, False), (DELAY, True)):
        path = _log(ever6, tmp_path, delay)
        started.clear()
        one, extra_one = identify(ever6, [path], [], FitSettings(**{**settings.__dict__, "workers": 1}))
        assert not started  # one process: no worker beside the delay
        two, extra_two = identify(ever6, [path], [], FitSettings(**{**settings.__dict__, "workers": 2}))
        assert len(started) == 1 and started[0] != os.getpid() and not forked  # the kept worker, no new fork
        assert (extra_two["delay"]["delay_s"] != 0.0) is kept
        assert extra_one["delay"] == extra_two["delay"] and extra_one["selection"] == extra_two["selection"]
        assert extra_one["inputs"] == extra_two["inputs"] and np.array_equal(one.phi, two.phi)


def test_without_fork_the_fit_pass_beside_the_delay_runs_here_and_leaves_the_passes_as_they_were(
        ever6, short_log, monkeypatch):
    """Where the platform cannot fork, the deferred pass runs in this process at result(): the same fit
    as one process makes, with the same progress calls, once each, in the same order (the recorder it
    puts in place for a worker taken away again)."""
    import multiprocessing

    settings = FitSettings(options=FitOptions(consistency="none"), cutoff_hz=20.0, prior=0.0)
    said: dict[int, list[tuple]] = {1: [], 2: []}
    one, extra_one = identify(ever6, [short_log], [], FitSettings(**{**settings.__dict__, "workers": 1}),
                              progress=lambda *call: said[1].append(call))
    monkeypatch.setattr(multiprocessing, "get_all_start_methods", lambda: ["spawn"])
    two, extra_two = identify(ever6, [short_log], [], FitSettings(**{**settings.__dict__, "workers": 2}),
                              progress=lambda *call: said[2].append(call))
    assert np.array_equal(one.phi, two.phi) and extra_one["delay"] == extra_two["delay"]
    assert said[2] == said[1] and said[1]


def test_the_delay_bracket_in_two_processes_gives_the_serial_choice(ever6, tmp_path, monkeypatch):
    """A log longer than a block (shrunk to 1000 samples): no fit pass beside the delay, so the first
    bracket's ±h passes run in two processes. The same delay record and fit as one process gives."""
    import sysid.estimation.passes as passes
    import sysid.threads as threads
    from tests.estimation.test_delay_choice import DELAY, _log

    monkeypatch.setattr(passes, "BLOCK_SAMPLES", 1000)
    mapped: list[int] = []
    real = threads.fork_map
    monkeypatch.setattr(threads, "fork_map", lambda fn, items, workers, in_child=None, spare=None: (
        mapped.append(len(list(items))), real(fn, items, workers, in_child, spare))[1])
    path = _log(ever6, tmp_path, DELAY)
    settings = FitSettings(options=FitOptions(consistency="none"), cutoff_hz=20.0, prior=0.0)
    one, extra_one = identify(ever6, [path], [], FitSettings(**{**settings.__dict__, "workers": 1}))
    assert not mapped
    two, extra_two = identify(ever6, [path], [], FitSettings(**{**settings.__dict__, "workers": 2}))
    assert mapped == [3]  # the bracket's delays at once: 0 and ±h (the cut-off was given: no choice scored 0)
    assert extra_one["delay"] == extra_two["delay"] and extra_two["delay"]["delay_s"] != 0.0
    assert np.array_equal(one.phi, two.phi)


def test_a_log_decoded_in_spans_gives_the_fit_of_one_reading(ever6, tmp_path, monkeypatch):
    """Two workers decode the training log in two byte spans (sysid.dataset.mcap_spans; the size
    floor lowered for a 4 s log): the same fit, selection and inputs record as one process makes."""
    import multiprocessing
    import os

    import sysid.dataset.mcap_spans as mcap_spans
    from tests.helpers import recorded_log

    monkeypatch.setattr(mcap_spans, "MIN_SPAN_BYTES", 0)
    path = recorded_log(ever6, tmp_path / "log.mcap")
    marks = tmp_path / "spans.txt"  # each span decoded says so here, whichever process decodes it
    real = mcap_spans.iter_span

    def span(*args):
        with open(marks, "a") as out:
            out.write(f"{os.getpid()} {args[2]}\n")
        return real(*args)

    monkeypatch.setattr(mcap_spans, "iter_span", span)
    settings = FitSettings(options=FitOptions(consistency="none"), prior=0.0)
    one, extra_one = identify(ever6, [path], [], FitSettings(**{**settings.__dict__, "workers": 1}))
    assert not marks.exists()  # one process: read whole
    two, extra_two = identify(ever6, [path], [], FitSettings(**{**settings.__dict__, "workers": 2}))
    if "fork" in multiprocessing.get_all_start_methods():
        assert len(marks.read_text().splitlines()) == 2  # both spans, each once
    assert extra_one["selection"] == extra_two["selection"] and extra_one["inputs"] == extra_two["inputs"]
    assert np.array_equal(one.phi, two.phi) and one.warnings == two.warnings
