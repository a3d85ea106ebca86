"""What runs several stages: the fit runner (arm, payload, drive-gain jobs) and, later, the demo.

The pipeline layer sits above the stages: it may import any of them, none of them imports it.
"""

from __future__ import annotations

from sysid.pipeline.fit_job import fit_summary, motors_file_of, parse_friction_option, parse_number_or, run_fit, run_fit_job

__all__ = ["fit_summary", "motors_file_of", "parse_friction_option", "parse_number_or", "run_fit", "run_fit_job"]
