"""One pass over a training or validation log: its blocks in, its normal equations and description out.

:class:`Passes` is what :func:`sysid.estimation.pipeline.identify` runs for every pass: over a
file as it is read (the fit of given options, the validation files), or over the
:class:`~sysid.estimation.raw_store.RawStore` the file was decoded into once (the candidates'
passes and the fit of the chosen options: the same samples, bit for bit, without decoding
the file again). Each file's sha256 is computed once, whatever the passes.
"""

from __future__ import annotations

import hashlib
import math
import threading
import warnings
from collections.abc import Callable, Iterator
from dataclasses import replace
from pathlib import Path

from sysid.errors import DatasetError, DatasetWarning, InputError
from sysid.estimation.accumulate import check_dataset, dataset_normal_equations, uniform_dt
from sysid.estimation.cv_subset import CV_BLOCKS
from sysid.estimation.diagnostics import LogStats
from sysid.estimation.kept_rate import scoring_step
from sysid.estimation.raw_store import RawStore
from sysid.regressor.normal_equations import NormalEquations
from sysid.regressor.regressor import Regressor
from sysid.signals.filtering import Preprocessing

__all__ = ["BLOCK_SAMPLES", "Decoding", "FoldGroups", "Passes", "cv_chunk", "sha256_of"]

#: Samples read from a log at a time: the fit's memory does not grow with the log's length.
BLOCK_SAMPLES = 50_000


def sha256_of(path: str | Path) -> str:
    """Hex sha256 of a file's bytes."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


class _Counter:
    """Counts the samples of blocks passing through."""

    def __init__(self) -> None:
        self.samples = 0

    def wrap(self, blocks):
        for block in blocks:
            self.samples += block.n_samples
            yield block


class FoldGroups(list):
    """A log's windows' normal equations, summed into at most ``2·CV_BLOCKS`` contiguous groups.

    With the default windows a log's cross-validation parts are its CV_BLOCKS time blocks
    (:func:`cv_chunk`); with a ``chunk`` of the user's each window is a part, and a log of
    hundreds of windows needs a few folds, not one per window (each kept with its per-joint
    Gram products, 2.7 MB for 12-joint ever6). Windows are added to the last group until it
    holds ``size`` of them; past the limit neighbouring groups are merged pairwise and ``size``
    doubles, so the groups stay contiguous and equal but for the last.
    """

    def __init__(self, limit: int = 2 * CV_BLOCKS) -> None:
        super().__init__()
        self.limit, self.size, self.counts = limit, 1, []

    def append(self, part) -> None:  # type: ignore[override]
        if self.counts and self.counts[-1] < self.size:
            self[-1] = self[-1] + part
            self.counts[-1] += 1
        else:
            super().append(part)
            self.counts.append(1)
        if len(self) > self.limit:
            pairs = range(0, len(self), 2)
            merged = [self[i] + self[i + 1] if i + 1 < len(self) else self[i] for i in pairs]
            self.counts = [sum(self.counts[i:i + 2]) for i in pairs]
            self[:] = merged
            self.size *= 2


def cv_chunk(n_samples: int, spec: Preprocessing, dt: float) -> int:
    """Samples per time block so that a log's kept samples make CV_BLOCKS blocks (a multiple of the decimation)."""
    kept = max(n_samples - 2 * spec.trim_samples(dt), spec.decimate)
    chunk = int(math.ceil(kept / CV_BLOCKS))
    return max(spec.decimate, chunk + (-chunk) % spec.decimate)


class Passes:
    """Passes over logs with one fit's settings (:class:`sysid.estimation.pipeline.FitSettings`).

    Args:
        settings: the fit's settings (preprocessing overrides, chunk, source).
        accumulated: the regressor whose columns are summed.
        workers: processes for a pass over a log longer than one block (capped by the caller).
        executor: a Dask executor, or None.
        progress: called with (label, done, total) as windows finish, or None.
    """

    def __init__(self, settings, accumulated: Regressor, workers: int, executor=None,
                 progress: Callable[[str, int, int], None] | None = None) -> None:
        self.settings, self.accumulated, self.workers = settings, accumulated, workers
        self.executor, self.progress = executor, progress
        self.quiet = threading.Event()  # set in forked candidate workers: the parent alone reports progress
        self.hashes: dict[Path, str] = {}
        self.raw_samples: dict[Path, int] = {}
        self.dts: dict[Path, float] = {}
        self.delay_s: float | None = None  # the torque's delay behind the kinematics [s], None: the settings'

    def read(self, path: Path) -> Iterator:
        """The file's blocks as read (a dataset MCAP, or what the settings' source reads)."""
        source = self.settings.source
        if source is not None:
            return source.chunks(path, BLOCK_SAMPLES)  # type: ignore[attr-defined]
        from sysid.dataset import iter_dataset_chunks

        return iter_dataset_chunks(path, BLOCK_SAMPLES)

    def store(self, path: Path, stats: LogStats, into: RawStore | None = None) -> RawStore:
        """Decode the file once into a :class:`RawStore` of the identified joints (``into`` when given,
        empty; ``stats`` watch it).

        A dataset MCAP file is decoded in byte spans, one per worker (:mod:`sysid.dataset.mcap_spans`),
        each into a store of its own, the parts then joined in order: the same rows and statistics.
        A file the spans cannot take (truncated, another layout, a reading error) is decoded whole,
        and says there what it says; so is another source's log.

        Raises:
            InputError: fewer than 2 samples. DatasetError: non-uniform or non-finite samples.
        """
        joints = tuple(self.accumulated.robot.joints)
        store = into if into is not None else RawStore(joints)
        try:
            if self.workers >= 2 and self.executor is None and self.reads_dataset(path):
                from sysid.dataset.mcap_spans import spans

                cut = spans(path, self.workers)
                if cut:
                    try:
                        return self._stored(path, store, *self._decoded_in_spans(path, stats, joints, cut, store))
                    except (DatasetError, InputError):
                        store.clear()  # decoded whole below, which says what it says
            raw, dt, _, _ = _fill(store, self.read(path), stats, joints, str(path))
        except BaseException:
            store.close()
            raise
        return self._stored(path, store, raw, dt)

    def reads_dataset(self, path: Path) -> bool:
        """Whether ``path`` is read as a sysid dataset MCAP file (not through another source's importer)."""
        source = self.settings.source
        return source is None or bool(getattr(source, "reads_dataset", lambda _: False)(path))

    def decoding(self, paths: list[Path], stats: list[LogStats]) -> Decoding:
        """:meth:`store` of every file of ``paths`` started in a forked worker (:class:`Decoding`), while
        this process goes on (the fit's regressor, bounds and base parameters); each file's ``stats``
        filled when its stores are taken."""
        return Decoding(self, paths, stats)

    def _stored(self, path: Path, store: RawStore, raw: int, dt: float | None) -> RawStore:
        """The filled ``store`` of ``path``, its sample time and raw samples noted (``raw``, ``dt`` [s])."""
        if store.n_samples < 2 or dt is None:
            store.close()
            raise InputError(f"{path}: fewer than 2 samples; record longer")
        self.dts[path], self.raw_samples[path] = dt, raw
        return store

    def _decoded_in_spans(self, path: Path, stats: LogStats, joints: tuple[str, ...],
                          cut: list, store: RawStore) -> tuple[int, float]:
        """The spans ``cut`` of ``path`` decoded each into its own store by a forked worker (or this
        process; the first into ``store``), joined in order into ``store``: (its raw samples, the
        sample time [s]); the parts' statistics merged into ``stats`` once every part is taken (left
        alone otherwise).

        Raises:
            DatasetError, InputError: a part failed or warned, or the parts do not follow on (the
                whole reading says what).
        """
        from sysid.dataset.mcap_spans import iter_span
        from sysid.threads import fork_map

        parts = [store] + [RawStore(joints) for _ in cut[1:]]  # made before the fork: each worker fills its own

        def decode(k: int) -> tuple:
            seen = LogStats(stats.where)
            with warnings.catch_warnings():
                warnings.simplefilter("error", DatasetWarning)  # what the whole reading warns about: not split
                try:
                    got = _fill(parts[k], iter_span(path, BLOCK_SAMPLES, *cut[k]), seen, joints, str(path))
                except DatasetWarning as exc:
                    raise DatasetError(f"{path}: span {k} warns: {exc}") from None
            return parts[k].n_samples, seen, got

        try:
            done = fork_map(decode, range(len(cut)), self.workers, in_child=self.quiet.set)
            raw, step, last = 0, None, None
            for k, (n, seen, (got, dt_k, first, end)) in enumerate(done):
                parts[k].n_samples = n  # filled in a worker: its count came back
                if k == 0:
                    step = dt_k
                elif step is None or dt_k is None or abs(dt_k - step) > 1e-9 * step or \
                        abs(first - last - step) > 0.01 * step:
                    raise DatasetError(f"{path}: span {k} does not follow on from span {k - 1}")
                else:
                    store.extend(parts[k])
                raw, last = raw + got, end
            # the sample time as the whole reading takes it: from its first block (its own rounding)
            head = store.rows(0, BLOCK_SAMPLES).t
            dt = uniform_dt(head, str(path)) if len(head) >= 2 else None
            for _, seen, _ in done:  # all parts taken: their statistics are the log's
                stats.merge(seen)
        finally:
            for part in parts[1:]:
                part.close()
        return raw, dt

    @staticmethod
    def one_process(n_first: int) -> bool:
        """Whether a pass over a log whose first block holds ``n_first`` samples runs in this process alone:
        processes only for a log longer than one block (a shorter one accumulates in well under a
        second here, less than starting a pool costs)."""
        return n_first < BLOCK_SAMPLES

    def spec(self, path: Path, cutoff: float | None, trim_s: float | None = None) -> Preprocessing:
        """The preprocessing of a pass over ``path`` (decoded already) at ``cutoff`` (None: the settings')."""
        spec = self.settings.preprocessing(self.dts[path], cutoff)
        if self.delay_s is not None:  # a delay candidate, or the one chosen (sysid.estimation.delay_choice)
            spec = replace(spec, delay_s=self.delay_s)
        return replace(spec, trim_s=trim_s) if trim_s is not None else spec

    def normal_equations(self, path: Path, cutoff: float | None = None, store: RawStore | None = None,
                         stats: LogStats | None = None, trim_s: float | None = None, parts: list | None = None,
                         part_size: int | None = None, report: bool = True,
                         pool: bool = True, scoring: bool = False) -> tuple[NormalEquations, dict]:
        """One pass over ``path`` (from ``store`` when given): its normal equations and its ``inputs`` entry.

        ``pool=False`` keeps the pass in this process (a candidate's, in a forked worker already);
        ``scoring=True`` is a candidate's scoring pass (the regressor filtered at the kept rate,
        :mod:`sysid.estimation.kept_rate`), not the fit's.

        Raises:
            InputError: fewer than 2 samples.
        """
        settings = self.settings
        counted = _Counter()
        if store is not None:
            stream: Iterator = store.blocks(BLOCK_SAMPLES)
            dt, n_first = self.dts[path], min(store.n_samples, BLOCK_SAMPLES)
        else:
            blocks = self.read(path)
            first = next(blocks, None)
            if first is None or first.n_samples < 2:
                raise InputError(f"{path}: fewer than 2 samples; record longer")
            dt = self.dts[path] = uniform_dt(first.t, str(path))
            n_first = first.n_samples
            stream = _chain(first, blocks)  # the stream holds the block until it is cut (not the whole pass)
            del first
            if stats is not None:
                stream = stats.watch(stream)
        spec = self.spec(path, cutoff, trim_s)
        shown = report and self.progress is not None and not self.quiet.is_set()
        progress = (lambda d, t: self.progress(path.name, d, t)) if shown else None  # type: ignore[misc]
        workers = 1 if self.executor is not None or self.one_process(n_first) or not pool else self.workers
        ne = dataset_normal_equations(self.accumulated, counted.wrap(stream), spec, dt, settings.chunk, workers,
                                      progress, where=str(path), executor=self.executor, parts=parts,
                                      part_size=part_size, step=scoring_step(spec, dt) if scoring else 1)
        if path not in self.hashes:  # once per file, not per pass (a 1 h, 1 kHz log is gigabytes)
            self.hashes[path] = sha256_of(path)
        raw = self.raw_samples.get(path, counted.samples) if store is not None else counted.samples
        info = {"path": str(path), "sha256": self.hashes[path], "samples_raw": raw,
                "samples_used": ne.n_samples, "preprocessing": spec.to_dict(dt), "dt": dt,
                **(settings.source.describe(path) if settings.source is not None else {})}  # type: ignore[attr-defined]
        return ne, info


class Decoding:
    """The training files decoded into their stores (:meth:`Passes.store`) by a forked worker while the
    caller goes on (:func:`sysid.threads.fork_background`; where it cannot fork, with one worker, or
    for logs another source imports, at :meth:`result`, in this process). Its stores are made here, before the fork, so that their
    files are this process's; the worker hands back their row counts, sample times, raw counts and
    statistics, and the warnings it met, said again here. A context manager: leaving it ends the
    worker, and closes the stores unless :meth:`result` took them.
    """

    def __init__(self, passes: Passes, paths: list[Path], stats: list[LogStats]) -> None:
        from sysid.heap import reuse_freed_arrays
        from sysid.threads import fork_background

        joints = tuple(passes.accumulated.robot.joints)
        self._passes, self._paths, self._stats = passes, list(paths), list(stats)
        self._stores = [RawStore(joints) for _ in self._paths]
        self._taken = False

        def decode() -> tuple[list, list]:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always", DatasetWarning)
                with reuse_freed_arrays():  # block after block of the same sizes
                    for path, store, stat in zip(self._paths, self._stores, self._stats):
                        passes.store(path, stat, store)
            got = [(store.n_samples, passes.dts[path], passes.raw_samples[path], stat)
                   for path, store, stat in zip(self._paths, self._stores, self._stats)]
            return got, [(str(w.message), w.category) for w in caught]

        # another source's import keeps what it learns (the grid of every later log, its summary) in
        # this process's source object: such logs are read here, at result()
        datasets = all(passes.reads_dataset(path) for path in self._paths)
        workers = passes.workers if passes.executor is None and datasets else 1
        self._background = fork_background(decode, workers, in_child=passes.quiet.set)

    def result(self) -> list[RawStore]:
        """The filled stores, in the files' order (the worker's errors raised here)."""
        got, said = self._background.result()
        for message, category in said:
            warnings.warn(message, category, stacklevel=2)
        for path, store, stat, (n, dt, raw, seen) in zip(self._paths, self._stores, self._stats, got):
            store.n_samples = n  # filled in the worker: its count came back
            self._passes.dts[path], self._passes.raw_samples[path] = dt, raw
            if seen is not stat:  # the worker's copy of the statistics
                stat.merge(seen)
        self._taken = True
        return list(self._stores)

    def __enter__(self) -> Decoding:
        return self

    def __exit__(self, *exc) -> None:
        self._background.close()
        if not self._taken:
            for store in self._stores:
                store.close()


def _fill(store: RawStore, blocks: Iterator, stats: LogStats, joints: tuple[str, ...],
          where: str) -> tuple[int, float | None, float, float]:
    """Check each block (joints, finite values, uniform times that follow on) into ``store``, ``stats``
    watching them: (raw samples read, the sample time of the first block [s] (None: it holds fewer
    than 2 samples), the first and last sample's times [s] (NaN: none))."""
    counted = _Counter()
    state: dict = {"dt": None, "first": math.nan, "last": None}

    def checked():
        for block in stats.watch(counted.wrap(blocks)):
            if block.n_samples == 0:
                continue
            ds = check_dataset(block, joints, where)
            last, dt = state["last"], state["dt"]
            if last is None and ds.n_samples >= 2:  # the first block's, as the passes' own reading takes it
                dt = state["dt"] = uniform_dt(ds.t, where)
            if dt is not None and last is not None and abs(float(ds.t[0]) - last - dt) > 0.01 * dt:
                raise DatasetError(f"{where}: sample times jump from {last:.6g} s to {ds.t[0]:.6g} s; "
                                   "resample on import")
            if ds.n_samples > 1:
                uniform_dt(ds.t, where)
            if last is None:
                state["first"] = float(ds.t[0])
            state["last"] = float(ds.t[-1])
            yield ds

    store.fill(checked())
    return counted.samples, state["dt"], state["first"], state["last"] if state["last"] is not None else math.nan


def _chain(first, rest: Iterator) -> Iterator:
    yield first
    yield from rest
