"""User environment shapes (a table plane, a box) from a small YAML: ``--environment env.yaml``.

::

    # env.yaml: shapes fixed in the robot's base frame, lengths in m
    environment:
      - {name: table, plane: {normal: [0, 0, 1], offset: -0.35}}     # solid below z = -0.35
      - {name: cabinet, box: {size: [0.3, 0.4, 0.8], center: [0.6, 0, -0.2]}}
    intended_contact: []        # shapes the robot is meant to touch (reported, never refused)

Every shape is checked against every moving link (never against the robot's base, which is
fixed to the world). The shape forms are those of :mod:`sysid.collision.shapes`.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from sysid.collision.shapes import Shape, parse_shape
from sysid.errors import FileFormatError

__all__ = ["load_environment", "parse_environment"]


def parse_environment(data: object, where: str) -> tuple[list[Shape], list[str]]:
    """Shapes and intended-contact names from parsed YAML (see the module docstring).

    Raises:
        FileFormatError: not a mapping with an ``environment`` list, a bad shape, duplicate names.
    """
    if not isinstance(data, Mapping) or not isinstance(data.get("environment"), list):
        raise FileFormatError(f"{where}: expected a mapping with 'environment: [shapes]', e.g. "
                         "environment: [{name: table, plane: {normal: [0, 0, 1], offset: -0.35}}]")
    unknown = sorted(set(data) - {"environment", "intended_contact"})
    if unknown:
        raise FileFormatError(f"{where}: unknown key(s) {unknown}; expected 'environment' and optional 'intended_contact'")
    shapes = [parse_shape(e, f"{where}: environment[{k}]", link=None, default_name=f"env{k}")
              for k, e in enumerate(data["environment"])]
    names = [s.name for s in shapes]
    if len(set(names)) != len(names):
        raise FileFormatError(f"{where}: environment shape names must be unique, got {names}")
    intended = data.get("intended_contact") or []
    if not isinstance(intended, list) or not set(map(str, intended)) <= set(names):
        raise FileFormatError(f"{where}: intended_contact must list environment shape names among {names}, got {intended!r}")
    return shapes, [str(n) for n in intended]


def load_environment(path: str | Path) -> tuple[list[Shape], list[str]]:
    """Read ``env.yaml``: (shapes, intended-contact names).

    Raises:
        FileFormatError: unreadable file, bad YAML or content (one line naming the entry).
    """
    from sysid.collision.sources import read_yaml

    return parse_environment(read_yaml(path, "environment"), str(path))
