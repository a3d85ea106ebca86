"""sysid: robot system identification from motor current.

The pipeline, one subpackage per stage: :mod:`sysid.model` (robots), :mod:`sysid.regressor`
(the linear-in-parameters dynamics), and the stages that build on them.
"""

from __future__ import annotations

from sysid.errors import SysidError

__all__ = ["SysidError", "__version__"]

__version__ = "0.1.0"
