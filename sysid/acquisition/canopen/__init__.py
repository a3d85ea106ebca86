"""CiA 402 drives over CANopen: units and objects, emulated drives, the bus link, the master, the decoder.

Needs the ``canopen`` extra (python-can and canopen); every module imports them lazily, so
``import sysid.acquisition.canopen`` costs nothing until a bus is opened.
"""

from __future__ import annotations

__all__: list[str] = []
