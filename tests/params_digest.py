"""A digest of a params.json's numbers, to pin results across refactors (issue 15).

Two runs of ``sysid demo --quick`` give the same parameters, scores and reports, but not the same
files byte for byte: params.json carries its creation time and the input paths, and the MCAP logs
it hashes carry their own write times. The digest drops exactly those keys (``created``, ``path``,
``dataset``, ``sha256``) and hashes the rest as canonical JSON, so any change of a number, a
warning or a chosen option changes it. Run as a script on a file to print its digest.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path
from typing import Any

__all__ = ["VOLATILE_KEYS", "params_digest"]

VOLATILE_KEYS = frozenset({"created", "path", "dataset", "sha256"})


def _strip(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _strip(v) for k, v in value.items() if k not in VOLATILE_KEYS}
    if isinstance(value, list):
        return [_strip(v) for v in value]
    return value


def params_digest(path: Path | str) -> str:
    """The sha256 of a params.json without its volatile keys (hex, 64 characters)."""
    content = json.loads(Path(path).read_text(encoding="utf-8"))
    return hashlib.sha256(json.dumps(_strip(content), sort_keys=True).encode()).hexdigest()


if __name__ == "__main__":
    print(params_digest(sys.argv[1]))
