"""``sysid import trace.asc|.blf|.log --drives drives.yaml``: a CAN trace of a CiA 402 run → a dataset.

python-can's log readers (``can.LogReader``: Vector ASC and BLF, candump ``.log``, and the
other formats it knows) give the frames; :class:`~sysid.acquisition.canopen.decode.CycleDecoder`
turns them into samples exactly as the recorder does live (same rules: a sample per SYNC
with every drive's TPDOs and every drive powered; the reference from the RPDO targets), so a
trace written during ``sysid record --drives ... --can-log`` imports to the recording's own
samples. The PDO layout is the one ``sysid record`` maps (:mod:`.cia402`); a trace of
drives mapped otherwise decodes to nothing and is refused.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sysid.acquisition.canopen.cia402 import JointScale
from sysid.acquisition.canopen.decode import CycleDecoder, Samples
from sysid.acquisition.metadata import file_sha256, metadata_header
from sysid.dataset.can_frames import CanFrames
from sysid.errors import DatasetError, FileFormatError, InputError
from sysid.model.drives import torque_from_current
from sysid.model.drives_yaml import DrivesSpec
from sysid.model.robot import RobotSpec

__all__ = ["TRACE_SUFFIXES", "TraceImport", "read_trace", "decode_trace", "import_trace"]

#: Suffixes read as CAN traces (python-can's readers).
TRACE_SUFFIXES = (".asc", ".blf", ".log", ".trc")


@dataclass(frozen=True, eq=False)
class TraceImport:
    """A decoded trace.

    Attributes:
        output: the dataset written (None when only decoded).
        dataset: the samples as a dataset.
        frames: frames read. syncs: SYNC frames. missed_periods: SYNC periods without a SYNC.
    """

    output: Path | None
    dataset: object
    frames: int
    syncs: int
    missed_periods: int

    def as_dict(self) -> dict:
        """JSON-friendly form."""
        ds = self.dataset
        return {"output": None if self.output is None else str(self.output), "n_samples": ds.n_samples,
                "joints": list(ds.names), "frames": self.frames, "sync_frames": self.syncs,
                "missed_periods": self.missed_periods,
                "duration_s": float(ds.t[-1] - ds.t[0]) if ds.n_samples else 0.0}


def read_trace(path: str | os.PathLike[str]) -> CanFrames:
    """The data frames of a trace, in file order.

    Raises:
        FileFormatError: missing file, unknown suffix, or unreadable trace.
    """
    import can

    path = Path(path)
    if not path.is_file():
        raise FileFormatError(f"{path}: CAN trace not found; give an .asc, .blf or candump .log file")
    if path.suffix.lower() not in TRACE_SUFFIXES:
        raise FileFormatError(f"{path}: expected a CAN trace ({', '.join(TRACE_SUFFIXES)}); convert it first")
    rows = []
    try:
        for msg in can.LogReader(path):
            if msg.is_error_frame or msg.is_remote_frame or msg.is_extended_id:
                continue
            rows.append((msg.timestamp, msg.arbitration_id, bytes(msg.data), not msg.is_rx))
    except Exception as exc:  # python-can raises many kinds on a damaged file
        raise FileFormatError(f"{path}: python-can cannot read it as a CAN trace ({type(exc).__name__}: {exc}); "
                              "check the format") from None
    m = len(rows)
    data = np.zeros((m, 8), dtype=np.uint8)
    for k, r in enumerate(rows):
        data[k, : len(r[2])] = np.frombuffer(r[2][:8], dtype=np.uint8)
    return CanFrames(np.array([r[0] for r in rows], dtype=float), np.array([r[1] for r in rows], dtype=np.int64),
                     np.array([min(len(r[2]), 8) for r in rows], dtype=np.int64), data,
                     np.array([r[3] for r in rows], dtype=bool), np.zeros(m, dtype=np.int64))


def decode_trace(frames: CanFrames, robot: RobotSpec, drives: DrivesSpec) -> tuple[Samples, CycleDecoder]:
    """Samples of a trace's frames (the recorder's rules)."""
    drives = drives.for_joints(robot.joints)
    decoder = CycleDecoder(drives, JointScale.of(drives.drives, robot.motors))
    samples = Samples.concat([decoder.feed(frames), decoder.finish()], len(drives.drives))
    return samples, decoder


def import_trace(src: str | os.PathLike[str], robot: RobotSpec, drives: DrivesSpec,
                 output: str | os.PathLike[str] | None = None) -> TraceImport:
    """Decode a CAN trace into a dataset (and write it when ``output`` is given).

    Raises:
        FileFormatError: the trace cannot be read.
        DatasetError: no period with every drive's PDOs and every drive powered.
        InputError: a joint without a drive or motor.
    """
    from sysid.dataset import Dataset, write_dataset

    src = Path(src)
    frames = read_trace(src)
    samples, decoder = decode_trace(frames, robot, drives)
    if len(samples) < 2:
        raise DatasetError(f"{src}: {len(samples)} complete periods decoded from {len(frames)} frames "
                           f"({decoder.syncs} SYNC); expected the TPDOs of node ids "
                           f"{[d.node_id for d in drives.for_joints(robot.joints).drives]} after each SYNC, as "
                           "sysid record maps them; check --drives")
    if len(np.unique(samples.t)) != len(samples):
        raise InputError(f"{src}: two periods share a time stamp; the trace's clock is broken")
    spec = drives.for_joints(robot.joints)
    meta = metadata_header(robot, "import", "sysid.acquisition.canopen.trace", spec.rate, spec.sync_period)
    meta["original_file"] = src.name
    meta["sha256"] = file_sha256(src)
    meta["canopen"] = {"drives": drives.source, "frames": len(frames), "sync_frames": decoder.syncs}
    meta["measured"] = ["q", "dq", "current"]
    ds = Dataset(samples.t, samples.q, samples.dq, samples.current,
                 torque_from_current(samples.current, robot.torque_per_amp()), names=robot.joints, metadata=meta,
                 q_ref=samples.q_ref, dq_ref=samples.dq_ref)
    out = None
    if output is not None:
        out = write_dataset(ds, output)
    cycles = samples.cycle
    missed = int(np.sum(np.diff(cycles) - 1)) if len(cycles) > 1 else 0
    return TraceImport(out, ds, len(frames), decoder.syncs, missed)
