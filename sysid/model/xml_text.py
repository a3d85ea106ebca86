"""XML (URDF, MJCF, package.xml) parsed safe by construction: no entity declarations, one-line errors.

Python's ``xml.etree`` parser expands internal entities (a "billion laughs" document of a few
hundred bytes grows to gigabytes, or trips expat's amplification limit with a ``ParseError``)
and pinocchio's URDF reader hands entity text through unexpanded. No robot description needs
entities, so a document that declares any (``<!ENTITY``, in a ``DOCTYPE`` internal subset) is
refused before any parser sees it, and a malformed one is a :class:`sysid.errors.ModelError`
naming the file, line and column. External entities and DTDs are never fetched.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path

from sysid.errors import ModelError
from sysid.paths import read_input_bytes

__all__ = ["check_xml_text", "parse_xml", "read_xml_text"]

_DECLARATION = re.compile(r"<!\s*(ENTITY|DOCTYPE[^>]*\[)", re.IGNORECASE)


def check_xml_text(text: str, where: str) -> str:
    """``text`` unchanged if it declares no entity (nor a DOCTYPE internal subset).

    Raises:
        ModelError: it does.
    """
    match = _DECLARATION.search(text)
    if match is not None:
        line = text.count("\n", 0, match.start()) + 1
        raise ModelError(f"{where}: line {line} declares XML entities (a DOCTYPE with an internal subset), "
                         "which robot descriptions never need and which can expand without bound or read other "
                         "files; remove the DOCTYPE")
    return text


def parse_xml(text: str, where: str) -> ET.Element:
    """The root element of XML ``text`` (checked by :func:`check_xml_text` first).

    Raises:
        ModelError: entity declarations, or not well-formed XML (the message gives line and column).
    """
    check_xml_text(text, where)
    try:
        return ET.fromstring(text)
    except ET.ParseError as exc:
        raise ModelError(f"{where}: not well-formed XML ({' '.join(str(exc).split())[:120]}); fix the file") from None


def read_xml_text(path: str | Path, what: str = "XML file") -> str:
    """The text of an XML file: a regular file within the input size limit, UTF-8, no entities.

    Raises:
        FileFormatError: see :func:`sysid.paths.read_input_bytes`.
        ModelError: not UTF-8, or entity declarations.
    """
    raw = read_input_bytes(path, what=what)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ModelError(f"{path}: not UTF-8 text (byte {exc.start}); save the {what} as UTF-8") from None
    return check_xml_text(text, str(path))
