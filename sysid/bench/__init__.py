"""Benchmarks of the hot paths against their bare-pinocchio floors (``sysid bench``).

* :mod:`~sysid.bench.data` — synthetic 1 kHz logs from the nominal model, streamed to MCAP;
* :mod:`~sysid.bench.floors` — the floors (bare pinocchio calls) and best-of-n timing;
* :mod:`~sysid.bench.memory` — peak RSS and wall time of a command in a child process (and the
  summed PSS of its process tree);
* :mod:`~sysid.bench.default_cost` — ``sysid fit`` with defaults against the fit given the options they chose;
* :mod:`~sysid.bench.sizes` — how much data each measurement uses (``SYSID_BENCH_SCALE``);
* :mod:`~sysid.bench.excite_rate`, :mod:`~sysid.bench.record_memory`, :mod:`~sysid.bench.methods`,
  :mod:`~sysid.bench.clearance` — excite at 1 kHz against 100 Hz, the recorder's peak RSS, IDIM-IV
  and DIDIM against least squares, the clearance check against bare coal;
* :mod:`~sysid.bench.suite` — the measurements, the report and its stable JSON form;
* :mod:`~sysid.bench.whole_job` — CSV to params.json in one process against the bare OLS floor.
"""

from __future__ import annotations

from sysid.bench.data import SyntheticLog, iter_synthetic_blocks, synthetic_dataset, write_synthetic_log
from sysid.bench.floors import aba_floor, best_time, observer_floor, regressor_floor
from sysid.bench.memory import ChildRun, run_child, sysid_command
from sysid.errors import BenchError
from sysid.bench.suite import KEYS, SCHEMA, TARGETS, BenchReport, BenchSizes, run_bench, sizes_from_env
from sysid.bench.whole_job import OLS_FLOOR, WHOLE_JOB_SCHEMA, WHOLE_JOB_TARGET, run_whole_job, write_job_inputs

__all__ = [
    "KEYS", "OLS_FLOOR", "SCHEMA", "TARGETS", "WHOLE_JOB_SCHEMA", "WHOLE_JOB_TARGET", "BenchError", "BenchReport", "BenchSizes", "ChildRun", "SyntheticLog", "aba_floor",
    "best_time", "iter_synthetic_blocks", "observer_floor", "regressor_floor", "run_bench", "run_child",
    "run_whole_job", "sizes_from_env", "synthetic_dataset", "sysid_command", "write_job_inputs",
    "write_synthetic_log",
]
