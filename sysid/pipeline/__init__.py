"""Pipeline: what runs several stages in a row, above every stage package.

A stage (``acquisition``, ``estimation``, ``runtime``, ...) never imports a sibling stage; work
that chains stages lives here: :mod:`~sysid.pipeline.demo` (``sysid demo``, the whole pipeline
into one folder) and :mod:`~sysid.pipeline.reach_run` (``sysid reach``, seed 001's reach run on
the simulated robot). Import the modules themselves (``from sysid.pipeline.demo import run_demo``).
"""

__all__ = ["demo", "reach_run"]
