"""A payload (params.json ``payload``) merged into an exported robot description.

:func:`sysid.model.payload.payload_link` gives the load as a fixed child link of the link it
is attached to, with its inertial at the COM; :func:`merge_payload_urdf` appends that link
and its fixed joint to a URDF (after the identified inertias are written: the exporter
clears the inertials of links rigidly attached to an identified link, and the load must stay
its own body). An MJCF exporter writes the same :class:`~sysid.model.payload.PayloadLink` as a
``<body>`` with ``<inertial pos mass diaginertia quat>`` (principal moments and axes).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

from sysid.errors import FileFormatError, InputError
from sysid.regressor.identified import IdentifiedModel
from sysid.model.payload import Payload, PayloadLink, payload_link
from sysid.model.xml_text import parse_xml

__all__ = ["payload_from_params", "merge_payload_urdf", "merged_urdf_of"]


def payload_from_params(params: IdentifiedModel) -> Payload | None:
    """The payload fitted on an identified arm, or None when it has none.

    Raises:
        InputError: a malformed ``payload`` object.
    """
    entry = params.payload
    if entry is None:
        return None
    try:
        return Payload(entry["link"], float(entry["mass"]), np.array(entry["com"], dtype=float),
                       np.array(entry["inertia"], dtype=float))
    except (KeyError, TypeError, ValueError) as exc:
        raise FileFormatError(f"params payload: malformed ({exc}); re-run sysid fit --payload") from None


def merge_payload_urdf(urdf: str, link: PayloadLink) -> str:
    """URDF text with the payload's fixed link appended.

    Raises:
        InputError: the parent link is not in the URDF, or the new name is taken.
    """
    root = parse_xml(urdf, "the robot's URDF")
    names = {e.get("name") for e in root.findall("link")}
    if link.parent not in names:
        raise InputError(f"payload: link {link.parent!r} is not in the robot's URDF; fit the payload on this robot")
    if link.name in names or link.joint_name in {e.get("name") for e in root.findall("joint")}:
        raise InputError(f"payload: the URDF already has a link or joint named {link.name!r}; export once")
    link_xml, joint_xml = link.urdf_elements()
    root.append(ET.fromstring(link_xml))
    root.append(ET.fromstring(joint_xml))
    return ET.tostring(root, encoding="unicode")


def merged_urdf_of(urdf: str, params: IdentifiedModel) -> str:
    """The URDF with the params' payload merged in (unchanged without one)."""
    payload = payload_from_params(params)
    return urdf if payload is None else merge_payload_urdf(urdf, payload_link(payload))
