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

from sysid.dataset.mcap_chunks import iter_dataset_chunks
from sysid.dataset.mcap_io import METADATA_NAME, SCHEMA_VERSION, TOPICS, DatasetWriter, write_dataset
from sysid.dataset.mcap_reader import read_dataset
from sysid.dataset.recover import Recovery, find_partials, recover
from sysid.dataset.record import OPTIONAL_CHANNELS, Dataset, canonical_time, time_to_ns
from sysid.dataset.ros2_bag import read_joint_state_topics
from sysid.errors import DatasetWarning  # what the readers warn with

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
