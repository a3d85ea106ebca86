"""Datasets: the :class:`Dataset` record and its MCAP (ROS 2 profile) reader and writer.

A dataset is one run: time t (N,) [s], joint positions q (N, n) [rad], velocities dq (N, n)
[rad/s], motor currents (N, n) [A] and motor-side joint torques tau = N·K·I (N, n) [N·m],
with joint names and JSON metadata, plus optional reference and ground-truth channels. Files
follow DESIGN.md ("Dataset"): ``write_dataset`` writes atomically, ``DatasetWriter`` streams
a recording crash-tolerantly, ``read_dataset`` reads complete or truncated files and
``iter_dataset_chunks`` streams them in blocks of bounded size; ``recover`` turns the
``.partial`` file of a killed recording into a complete, indexed one. ``read_joint_state_topics``
reads JointState topics of foreign ROS 2 bags (MCAP) for ``sysid import``.

Only this package imports ``mcap``; nothing here needs a robot model.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import TYPE_CHECKING

from sysid.errors import DatasetWarning  # what the readers warn with
from sysid.lazy import lazy_exports

if TYPE_CHECKING:
    import os

    from sysid.dataset.record import Dataset

# Loaded on first use: a CSV fit needs the Dataset record, not mcap (40-70 ms of imports).
_EXPORTS: dict[str, str] = {
    "Dataset": "sysid.dataset.record",
    "DatasetWriter": "sysid.dataset.mcap_io",
    "METADATA_NAME": "sysid.dataset.mcap_io",
    "OPTIONAL_CHANNELS": "sysid.dataset.record",
    "Recovery": "sysid.dataset.recover",
    "SCHEMA_VERSION": "sysid.dataset.mcap_io",
    "TOPICS": "sysid.dataset.mcap_io",
    "canonical_time": "sysid.dataset.record",
    "find_partials": "sysid.dataset.recover",
    "read_dataset": "sysid.dataset.mcap_reader",
    "read_joint_state_topics": "sysid.dataset.ros2_bag",
    "recover": "sysid.dataset.recover",
    "time_to_ns": "sysid.dataset.record",
    "write_dataset": "sysid.dataset.mcap_io",
}

__all__ = [
    "Dataset",
    "DatasetWarning",
    "DatasetWriter",
    "METADATA_NAME",
    "OPTIONAL_CHANNELS",
    "Recovery",
    "SCHEMA_VERSION",
    "TOPICS",
    "canonical_time",
    "find_partials",
    "iter_dataset_chunks",
    "read_dataset",
    "read_joint_state_topics",
    "recover",
    "time_to_ns",
    "write_dataset",
]



def iter_dataset_chunks(path: str | os.PathLike[str], max_samples: int) -> Iterator[Dataset]:
    """:func:`sysid.dataset.mcap_chunks.iter_dataset_chunks`, imported when first called: a fit
    names it for its inputs, and a fit of CSV logs never reads an MCAP file."""
    from sysid.dataset.mcap_chunks import iter_dataset_chunks as chunks

    return chunks(path, max_samples)


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
