"""Writing datasets as MCAP files with the ROS 2 profile (DESIGN.md, "Dataset").

Topics, all ``sensor_msgs/msg/JointState`` with the joint names, one message per sample:

=========================== ===============================================================
``/joint_states``           position = q [rad], velocity = dq [rad/s], effort = tau [N·m]
``/motor_current``          effort = current [A]
``/reference``              position = q_ref [rad], velocity = dq_ref [rad/s] (if present)
``/ground_truth/tau_ext``   effort = tau_ext_true [N·m] (simulated runs)
``/ground_truth/tau_motor`` effort = tau_motor_true [N·m] (simulated runs)
``/estimate/tau_ext``       effort = tau_ext_est [N·m] (observer replays, ``sysid replay``)
``/joint_torque_sensor``    effort = tau_sensor [N·m] (measured joint-torque sensors, if any)
=========================== ===============================================================

Header stamp and log time are t in integer nanoseconds. A metadata record named ``sysid``
holds ``schema`` (``sysid.dataset/1``), ``joints`` (JSON list) and ``metadata`` (the dataset's
JSON metadata). It is written first, before any message.

:func:`write_dataset` writes a whole dataset to a temporary file beside the target and renames
it. :class:`DatasetWriter` streams samples for recorders: into ``NAME.partial``, one chunk per
``flush_period`` of log time (or ``chunk_bytes`` of messages), each flushed to the OS, so a
killed recorder leaves a readable file missing at most the last ``flush_period`` of samples.
Only whole samples go into a chunk, so every topic of a kept sample survives together.
"""

from __future__ import annotations

import contextlib

import json
import os
from collections.abc import Sequence
from pathlib import Path
from types import TracebackType
from typing import IO, Any, Literal

import numpy as np

from sysid import __version__
from sysid.dataset.mcap_writer import ChunkedMcapWriter, SampleLayout, sample_layout
from sysid.atomic import atomic_write, check_output
from sysid.dataset.record import OPTIONAL_CHANNELS, Dataset, _as_float_array, time_to_ns
from sysid.dataset.ros2_schemas import JOINT_STATE, JOINT_STATE_MSGDEF, joint_state_layout
from sysid.errors import DatasetError, DatasetWarning, InputError

__all__ = ["SCHEMA_VERSION", "METADATA_NAME", "TOPICS", "DatasetWriter", "write_dataset"]

SCHEMA_VERSION = "sysid.dataset/1"
"""Value of ``schema`` in the ``sysid`` metadata record."""

METADATA_NAME = "sysid"
"""Name of the MCAP metadata record holding the dataset metadata."""

TOPICS: dict[str, tuple[str | None, str | None, str | None]] = {
    "/joint_states": ("q", "dq", "tau"),
    "/motor_current": (None, None, "current"),
    "/reference": ("q_ref", "dq_ref", None),
    "/ground_truth/tau_ext": (None, None, "tau_ext_true"),
    "/ground_truth/tau_motor": (None, None, "tau_motor_true"),
    "/estimate/tau_ext": (None, None, "tau_ext_est"),
    "/joint_torque_sensor": (None, None, "tau_sensor"),
}
"""Topic -> dataset channel carried in (position, velocity, effort); None leaves it empty."""

Compression = Literal["zstd", "lz4", "none"]
_REQUIRED = ("q", "dq", "current", "tau")


def _check_compression(compression: str) -> None:
    if compression not in ("zstd", "lz4", "none"):
        raise InputError(f"compression: expected 'zstd', 'lz4' or 'none', got {compression!r}; pick one")


class _McapSink:
    """An MCAP stream of whole samples; chunks end only where :meth:`flush` is called."""

    def __init__(
        self, stream: IO[bytes], names: tuple[str, ...], metadata: dict[str, Any], compression: Compression
    ) -> None:
        library = f"sysid/{__version__}"
        self._writer = ChunkedMcapWriter(stream, profile="ros2", library=library, compression=compression)
        self._writer.add_metadata(
            METADATA_NAME,
            {
                "schema": SCHEMA_VERSION,
                "joints": json.dumps(list(names)),
                "metadata": json.dumps(metadata, sort_keys=True),
            },
        )
        self._schema = self._writer.add_schema(JOINT_STATE, "ros2msg", JOINT_STATE_MSGDEF.encode())
        self._names = names
        self._layout: SampleLayout | None = None
        self.channels: tuple[str, ...] = ()
        self.sample_bytes = 1

    def open_topics(self, channels: Sequence[str]) -> None:
        """Register the topics that carry the given dataset channels (once)."""
        self.channels = tuple(channels)
        n = len(self._names)
        topics = []
        for topic, carried in TOPICS.items():
            used = tuple(c if c in channels else None for c in carried)
            if all(c is None for c in used):
                continue
            counts = tuple(n if c else 0 for c in used)
            cid = self._writer.add_channel(topic, self._schema, "cdr", {"offered_qos_profiles": ""})
            topics.append((cid, joint_state_layout(self._names, counts), used))
        self._layout = sample_layout(topics)
        self.sample_bytes = self._layout.size

    def add_topic(self, topic: str, schema_name: str, msgdef: str) -> int:
        """Register a topic of other fixed-size ``ros2msg`` messages; return its channel id."""
        schema = self._writer.add_schema(schema_name, "ros2msg", msgdef.encode())
        return self._writer.add_channel(topic, schema, "cdr", {"offered_qos_profiles": ""})

    def write_messages(self, channel_id: int, stamps: np.ndarray, payloads: np.ndarray) -> None:
        """Add M messages of a topic from :meth:`add_topic`: stamps (M,) int64 [ns], payloads (M, L) uint8."""
        self._writer.add_messages(channel_id, stamps, payloads)

    def write_block(self, stamps: np.ndarray, arrays: dict[str, np.ndarray]) -> None:
        """Add M samples: stamps (M,) int64 [ns], arrays channel -> (M, n) float64."""
        assert self._layout is not None
        self._writer.add_samples(self._layout, stamps, arrays)

    def flush(self) -> None:
        """Close the chunk in progress and hand everything to the OS."""
        self._writer.flush()

    def finish(self) -> None:
        """Write the summary and footer (the stream stays open)."""
        self._writer.finish()


def _fsync(stream: IO[bytes]) -> None:
    stream.flush()
    os.fsync(stream.fileno())


def write_dataset(ds: Dataset, path: str | os.PathLike[str], *, compression: Compression = "zstd") -> Path:
    """Write a dataset to one MCAP file, atomically (temporary file, then rename).

    Args:
        ds: the dataset; every array it holds is written.
        path: the target ``.mcap`` file; its directory must exist. An existing file is replaced.
        compression: chunk compression, ``zstd`` (default), ``lz4`` or ``none``.

    Returns:
        The path written.

    Raises:
        DatasetError: the directory does not exist or is not writable.
    """
    path = Path(path)
    _check_compression(compression)
    if not path.parent.is_dir():
        raise DatasetError(f"{path}: directory {path.parent} does not exist; create it first")
    if not os.access(path.parent, os.W_OK):
        raise DatasetError(f"{path}: cannot write in {path.parent}; choose a writable directory")
    with atomic_write(path, "wb") as stream:
        sink = _McapSink(stream, ds.names, ds.metadata, compression)
        sink.open_topics(ds.channels)
        stamps = time_to_ns(ds.t)
        step = 4096  # samples per chunk: about 1-8 MB of messages for 6-12 joints
        for start in range(0, ds.n_samples, step):
            sl = slice(start, start + step)
            sink.write_block(stamps[sl], {c: getattr(ds, c)[sl] for c in ds.channels})
            sink.flush()
        sink.finish()
    return path


class DatasetWriter:
    """Streaming, crash-tolerant writer of one dataset MCAP file, for recorders.

    Samples go to ``path.with_suffix(path.suffix + ".partial")``; :meth:`close` (or leaving
    the ``with`` block normally) finishes the file and renames it to ``path``. Leaving the
    block on an exception finishes the ``.partial`` file and leaves it there (readable). If
    the process is killed, the ``.partial`` file holds every sample up to the last flush,
    which happens whenever the samples since the previous one span ``flush_period`` of log
    time or ``chunk_bytes`` of message data; :func:`read_dataset` recovers them with a
    warning.

    The optional channels are fixed by the first :meth:`append`: later appends must give
    the same ones.

    Args:
        path: final ``.mcap`` path; its directory must exist.
        names: n joint names, in column order.
        metadata: JSON-serialisable dataset metadata, written first.
        flush_period: log time between flushes [s], > 0 (default 0.25 s).
        chunk_bytes: message bytes between flushes, > 0 (default 1 MiB).
        compression: chunk compression, ``zstd`` (default), ``lz4`` or ``none``.

    Raises:
        DatasetError: bad names or metadata, or the directory is missing or not writable.
        InputError: bad ``flush_period``, ``chunk_bytes`` or ``compression``.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        names: Sequence[str],
        metadata: dict[str, Any] | None = None,
        *,
        flush_period: float = 0.25,
        chunk_bytes: int = 1 << 20,
        compression: Compression = "zstd",
    ) -> None:
        if not flush_period > 0 or not chunk_bytes > 0:
            raise InputError(
                f"flush_period/chunk_bytes: expected > 0, got {flush_period!r}/{chunk_bytes!r}; "
                "use e.g. 0.25 s and 1 MiB"
            )
        _check_compression(compression)
        # A one-sample dataset validates names and metadata with the Dataset rules.
        zeros = np.zeros((1, len(names)))
        probe = Dataset(np.zeros(1), zeros, zeros, zeros, zeros, names=tuple(names), metadata=metadata or {})
        self.path = Path(path)
        self.partial_path = self.path.with_suffix(self.path.suffix + ".partial")
        if not self.path.parent.is_dir():
            raise DatasetError(f"{self.path}: directory {self.path.parent} does not exist; create it first")
        check_output(self.path, option="output")
        try:
            self._stream: IO[bytes] = open(self.partial_path, "wb")
        except OSError as exc:
            raise DatasetError(
                f"{self.partial_path}: cannot write there ({exc.strerror}); choose a writable directory"
            ) from None
        self.names = probe.names
        self._sink = _McapSink(self._stream, probe.names, probe.metadata, compression)
        self._sink.flush()  # header and metadata reach the OS before any sample
        self._flush_ns = int(round(flush_period * 1e9))
        self._chunk_bytes = int(chunk_bytes)
        self._optional: tuple[str, ...] | None = None
        self._last_ns: int | None = None
        self._flushed_ns: int | None = None
        self._pending: list[tuple[np.ndarray, np.ndarray]] = []
        self._pending_bytes = 0
        self._pending_messages: list[tuple[int, np.ndarray, np.ndarray]] = []
        self.n_samples = 0
        self.closed = False

    def add_topic(self, topic: str, schema_name: str, msgdef: str) -> int:
        """Add a topic of fixed-size messages other than JointState (e.g. raw CAN frames).

        Args:
            topic: the topic name (not one of :data:`TOPICS`).
            schema_name: its ROS 2 message type, e.g. ``sysid_msgs/msg/CanFrame``.
            msgdef: the ``ros2msg`` schema text.

        Returns:
            The handle for :meth:`append_messages`.
        """
        if topic in TOPICS:
            raise InputError(f"{self.path}: topic {topic} carries dataset channels; name another topic")
        return self._sink.add_topic(topic, schema_name, msgdef)

    def append_messages(self, handle: int, t: np.ndarray, payloads: np.ndarray) -> None:
        """Queue M messages of a topic from :meth:`add_topic`; they go out with the next flush.

        Args:
            handle: from :meth:`add_topic`.
            t: (M,) non-decreasing times [s] (the samples' time base).
            payloads: (M, L) uint8 CDR messages.
        """
        if self.closed:
            raise InputError(f"{self.path}: append after close; open a new DatasetWriter")
        stamps = np.round(np.asarray(t, dtype=float) * 1e9).astype(np.int64)
        if len(stamps):
            self._pending_messages.append((handle, stamps, np.ascontiguousarray(payloads, dtype=np.uint8)))

    def append(
        self,
        t: float | np.ndarray,
        q: np.ndarray,
        dq: np.ndarray,
        current: np.ndarray,
        tau: np.ndarray,
        q_ref: np.ndarray | None = None,
        dq_ref: np.ndarray | None = None,
        tau_ext_true: np.ndarray | None = None,
        tau_motor_true: np.ndarray | None = None,
        tau_ext_est: np.ndarray | None = None,
        tau_sensor: np.ndarray | None = None,
    ) -> None:
        """Append one sample (t scalar, arrays (n,)) or a block (t (M,), arrays (M, n)).

        Args:
            t: time [s] since the start, after every earlier sample (canonicalised to 1 ns).
            q: positions [rad]. dq: velocities [rad/s]. current: motor currents [A].
            tau: motor-side joint torque N·K·I [N·m].
            q_ref, dq_ref: commanded positions [rad] / velocities [rad/s], or None.
            tau_ext_true, tau_motor_true: simulated true torques [N·m], or None.
            tau_ext_est: external torque estimated by an observer [N·m], or None.
            tau_sensor: measured joint-torque sensors [N·m], or None.

        Raises:
            DatasetError: bad shapes or values, t not after the previous sample, or a set of
                optional channels different from the first append's.
            InputError: the writer is closed.
        """
        if self.closed:
            raise InputError(f"{self.path}: append after close; open a new DatasetWriter")
        given = {"q": q, "dq": dq, "current": current, "tau": tau, "q_ref": q_ref, "dq_ref": dq_ref,
                 "tau_ext_true": tau_ext_true, "tau_motor_true": tau_motor_true, "tau_ext_est": tau_ext_est,
                 "tau_sensor": tau_sensor}
        optional = tuple(c for c in OPTIONAL_CHANNELS if given[c] is not None)
        if self._optional is not None and optional != self._optional:
            raise DatasetError(
                f"{self.path}: expected the optional channels {list(self._optional)} of the first "
                f"append, got {list(optional)}; give the same channels in every append"
            )
        channels = _REQUIRED + optional
        try:
            stamps, block = self._validated(t, channels, [given[c] for c in channels])
        except DatasetError as exc:
            raise DatasetError(f"{self.path}: append: {exc}") from None
        if self._optional is None:
            self._optional = optional
            self._sink.open_topics(channels)
        m = len(stamps)
        if m == 0:
            return
        prev = self._last_ns if self._last_ns is not None else -1
        if stamps[0] < 0 or (np.diff(stamps, prepend=prev) <= 0).any() or stamps[-1] >= 2**31 * 10**9:
            raise DatasetError(
                f"{self.path}: expected t >= 0 s, strictly increasing (1 ns resolution) and after "
                f"the previous sample ({prev * 1e-9 if prev >= 0 else 'none'} s), got "
                f"[{stamps[0] * 1e-9}, {stamps[-1] * 1e-9}] s; append samples in time order"
            )
        if self._flushed_ns is None:
            self._flushed_ns = int(stamps[0])
        # Queue the samples; flush where the flush period or the byte budget runs out, cutting
        # long blocks there so chunks stay small whatever the block size.
        start = 0
        while start < m:
            due = int(np.searchsorted(stamps, self._flushed_ns + self._flush_ns, side="left"))
            room = -(-(self._chunk_bytes - self._pending_bytes) // self._sink.sample_bytes)
            stop = min(max(due + 1, start + 1), m, start + max(room, 1))
            self._pending.append((stamps[start:stop], block[:, start:stop]))
            self._pending_bytes += (stop - start) * self._sink.sample_bytes
            last = int(stamps[stop - 1])
            if last - self._flushed_ns >= self._flush_ns or self._pending_bytes >= self._chunk_bytes:
                self._flush_pending()
                self._flushed_ns = last
            start = stop
        self._last_ns = int(stamps[-1])
        self.n_samples += m

    def _validated(
        self, t: float | np.ndarray, channels: tuple[str, ...], values: list[Any]
    ) -> tuple[np.ndarray, np.ndarray]:
        """Return (stamps (M,) int64 [ns], block (channels, M, n) float64) or raise DatasetError."""
        n = len(self.names)
        if isinstance(t, (float, int, np.floating, np.integer)) and all(
            type(v) is np.ndarray and v.dtype == np.float64 and v.shape == (n,) for v in values
        ):  # fast path: one sample of float64 arrays
            block = np.stack(values)[:, None, :]
            if np.isfinite(block).all() and np.isfinite(t):
                return time_to_ns(np.array([float(t)])), block
        t_arr = np.asarray(t)
        single = t_arr.ndim == 0
        t_arr = _as_float_array("t", t_arr.reshape(-1), (t_arr.size,))
        shape = (len(t_arr), n)
        arrays = []
        for name, value in zip(channels, values):
            value = np.asarray(value)
            arrays.append(_as_float_array(name, value[None] if single else value, shape))
        return time_to_ns(t_arr), np.stack(arrays)

    def _flush_pending(self) -> None:
        for handle, stamps, payloads in self._pending_messages:
            self._sink.write_messages(handle, stamps, payloads)
        self._pending_messages = []
        if self._pending:
            stamps = np.concatenate([s for s, _ in self._pending])
            block = np.concatenate([b for _, b in self._pending], axis=1)
            self._sink.write_block(stamps, dict(zip(self._sink.channels, block)))
            self._pending, self._pending_bytes = [], 0
        self._sink.flush()

    def flush(self) -> None:
        """Flush the samples appended so far to the OS now."""
        if not self.closed:
            self._flush_pending()

    def close(self, *, keep_partial: bool = False) -> Path:
        """Finish the file; rename it to ``path`` unless ``keep_partial``.

        Returns:
            The path of the finished file (``path``, or ``partial_path`` if kept).

        Raises:
            DatasetError: no sample was appended (the partial file is kept for inspection).
        """
        if self.closed:
            return self.partial_path if keep_partial else self.path
        self.closed = True
        self._flush_pending()
        self._sink.finish()
        _fsync(self._stream)
        self._stream.close()
        if keep_partial:
            return self.partial_path
        if self.n_samples == 0:
            raise DatasetError(
                f"{self.path}: no sample was appended; nothing to save (kept {self.partial_path.name})"
            )
        os.replace(self.partial_path, self.path)
        return self.path

    def __enter__(self) -> DatasetWriter:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        if exc_type is None:
            self.close()
            return
        try:
            self.close(keep_partial=True)
        except Exception:  # the original exception matters more; the partial file stays
            self._stream.close()
        if self.n_samples == 0:  # nothing worth keeping: no .partial left behind
            with contextlib.suppress(OSError):
                os.unlink(self.partial_path)
        elif not issubclass(exc_type, KeyboardInterrupt) and self.partial_path.name not in str(exc):
            import warnings

            warnings.warn(DatasetWarning(f"{self.partial_path}: the {self.n_samples} samples written before the error "
                                         f"are kept there; save them with: sysid recover {self.partial_path} -o "
                                         f"{self.path}"), stacklevel=2)
