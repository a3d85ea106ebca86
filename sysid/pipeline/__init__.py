"""Pipeline: what runs several stages in a row, above every stage package.

A stage (``acquisition``, ``estimation``, ``runtime``, ...) never imports a sibling stage; work
that chains stages lives here: :mod:`~sysid.pipeline.fit_job` (``sysid fit``: the arm, payload
and drive-gain jobs), :mod:`~sysid.pipeline.demo` (``sysid demo``, the whole pipeline into one
folder) and :mod:`~sysid.pipeline.reach_run` (``sysid reach``, seed 001's reach run on the
simulated robot). None of the stages imports it.
"""

from __future__ import annotations

from sysid.pipeline.fit_job import fit_summary, motors_file_of, parse_friction_option, parse_number_or, run_fit, run_fit_job

__all__ = ["fit_summary", "motors_file_of", "parse_friction_option", "parse_number_or", "run_fit", "run_fit_job"]
