"""YAML as people write it: ``2e-5`` is a number.

PyYAML follows YAML 1.1, whose float pattern needs a dot in the mantissa and a sign in the
exponent: ``rotor_inertia: 2e-5`` or ``1e3`` come back as the *strings* ``"2e-5"`` and ``"1e3"``,
and a motors file is refused for a value any engineer reads as a number. YAML 1.2 (the current
version, and JSON's superset) reads them as floats. :func:`safe_load` is PyYAML's safe loader
with the YAML 1.2 float forms added (``1e3``, ``2E-5``, ``.5``, ``5.``, ``+1.5e+3``, ``.inf``,
``.nan``); everything else is as PyYAML reads it. Every YAML file sysid reads from a user
(motors, environment, bounds, column maps, mappings, params.yaml) goes through it.
"""

from __future__ import annotations

import re
from typing import Any

import yaml

__all__ = ["safe_load"]

_FLOAT_12 = re.compile(r"""^(?:
    [-+]?(?:[0-9][0-9_]*\.[0-9_]*|\.[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)?
  | [-+]?[0-9][0-9_]*[eE][-+]?[0-9]+
  | [-+]?\.(?:inf|Inf|INF)
  | \.(?:nan|NaN|NAN)
)$""", re.X)


class _Loader(yaml.SafeLoader):
    """PyYAML's safe loader with YAML 1.2's float forms."""


_Loader.yaml_implicit_resolvers = {k: list(v) for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()}
for _first in "-+.0123456789":
    _Loader.yaml_implicit_resolvers[_first] = [
        (tag, rx) for tag, rx in _Loader.yaml_implicit_resolvers.get(_first, []) if tag != "tag:yaml.org,2002:float"]
    _Loader.yaml_implicit_resolvers[_first].insert(0, ("tag:yaml.org,2002:float", _FLOAT_12))


def safe_load(text: str) -> Any:
    """``yaml.safe_load`` with YAML 1.2 floats (see the module docstring).

    Raises:
        yaml.YAMLError: what PyYAML raises for malformed YAML.
    """
    return yaml.load(text, Loader=_Loader)  # noqa: S506 - a SafeLoader subclass
