"""Packages whose exports load on first use (PEP 562): importing one submodule of a package
does not import its siblings (the CSV importer does not pull in the simulator, nor the dataset
record the MCAP reader and writer)."""

from __future__ import annotations

import importlib
import sys
import types
from collections.abc import Callable, Mapping
from typing import Any

__all__ = ["lazy_exports"]


class _Package(types.ModuleType):
    """A package that keeps exported functions sharing a submodule's name (``simulate``, ``recover``).

    Importing ``pkg.simulate`` sets the package attribute ``simulate`` to the submodule; an eager
    ``from ... import simulate`` used to override it with the function, and this keeps it so: the
    exported name stays the function, however imports happen.
    """

    _lazy_exports: Mapping[str, str] = {}

    def __setattr__(self, name: str, value: Any) -> None:
        if (isinstance(value, types.ModuleType) and self._lazy_exports.get(name) == value.__name__
                and hasattr(value, name)):
            value = getattr(value, name)
        super().__setattr__(name, value)


def lazy_exports(package: str, exports: Mapping[str, str]) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """Make ``package`` load each exported name from its module on first access.

    Args:
        package: the package's ``__name__``.
        exports: exported name -> module that defines it.

    Returns:
        The package's module-level ``__getattr__`` and ``__dir__``.
    """
    module = sys.modules[package]

    def __getattr__(name: str) -> Any:
        source = exports.get(name)
        if source is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(source), name)
        vars(module)[name] = value
        return value

    def __dir__() -> list[str]:
        return sorted(set(vars(module)) | set(getattr(module, "__all__", ())))

    module.__class__ = _Package
    module._lazy_exports = dict(exports)
    return __getattr__, __dir__
