"""Helpers of the importer tests: ROS 2 bags written by another writer (rosbags) and CSV text."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

__all__ = ["T0_NS", "motion", "write_bag", "write_csv"]

T0_NS = 1_700_000_000_123_000_000
"""An epoch start time [ns], as real bags carry."""

_STORE = get_typestore(Stores.ROS2_HUMBLE)
_JS = _STORE.types["sensor_msgs/msg/JointState"]
_HEADER = _STORE.types["std_msgs/msg/Header"]
_TIME = _STORE.types["builtin_interfaces/msg/Time"]


def write_bag(
    path: Path,
    topics: Mapping[str, Mapping[str, object]],
    *,
    storage: StoragePlugin = StoragePlugin.MCAP,
    version: int = 9,
) -> Path:
    """Write a ROS 2 bag of JointState topics with rosbags.

    Args:
        path: the bag directory to create (must not exist).
        topics: topic -> {"names": [...], "stamp_ns": (M,) int, "log_ns": (M,) int (default:
            the stamps), "position"/"velocity"/"effort": (M, n) arrays or None (empty field)}.
        storage: rosbag2 storage plugin (MCAP, or SQLITE3 for the rejection test).
        version: rosbag2 metadata version (8 or 9).

    Returns:
        The bag directory; its MCAP file is ``path / (path.name + ".mcap")``.
    """
    events = []
    with Writer(path, version=version, storage_plugin=storage) as writer:  # type: ignore[arg-type]
        for topic, spec in topics.items():
            conn = writer.add_connection(topic, _JS.__msgtype__, typestore=_STORE)
            stamps = np.asarray(spec["stamp_ns"], dtype=np.int64)
            logs = np.asarray(spec.get("log_ns", stamps), dtype=np.int64)
            for i in range(len(stamps)):
                events.append((int(logs[i]), topic, i, conn))
        events.sort(key=lambda e: (e[0], e[1]))
        for log_ns, topic, i, conn in events:
            spec = topics[topic]
            stamp = int(np.asarray(spec["stamp_ns"])[i])
            fields = {}
            for name in ("position", "velocity", "effort"):
                values = spec.get(name)
                fields[name] = np.ascontiguousarray(values[i], dtype=np.float64) if values is not None else np.zeros(0)
            msg = _JS(header=_HEADER(stamp=_TIME(sec=stamp // 10**9, nanosec=stamp % 10**9), frame_id="base"),
                      name=list(spec["names"]), **fields)
            writer.write(conn, log_ns, _STORE.serialize_cdr(msg, _JS.__msgtype__))
    return path


def write_csv(path: Path, header: Sequence[str] | None, rows: np.ndarray, *, delimiter: str = ",") -> Path:
    """Write rows with 17 significant digits (``repr`` round trip: parsing gives the same floats)."""
    lines = [delimiter.join(header)] if header is not None else []
    lines += [delimiter.join(repr(float(v)) for v in row) for row in np.asarray(rows)]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def motion(t: np.ndarray, n: int, seed: int = 0, amplitude: float = 1.5) -> tuple[np.ndarray, np.ndarray]:
    """Plausible joint motion: q (N, n) [rad] and its exact derivative dq [rad/s] at times t [s].

    Random phases and 0.2-0.8 Hz frequencies per joint; within the importer's plausibility
    checks (|q| < 4 pi, steps < pi, velocity consistent with position).
    """
    rng = np.random.default_rng(seed)
    freq, phase = rng.uniform(0.2, 0.8, n), rng.uniform(0, 2 * np.pi, n)
    w = 2 * np.pi * freq
    arg = w * np.asarray(t, dtype=float)[:, None] + phase
    return amplitude * np.sin(arg), amplitude * w * np.cos(arg)
