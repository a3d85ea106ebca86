"""sysid/model/xml_text.py: XML without entity declarations, malformed XML in one line."""

from __future__ import annotations

from pathlib import Path

import pytest

from sysid.errors import ModelError, SysidError
from sysid.model.xml_text import check_xml_text, parse_xml, read_xml_text

LAUGHS = ('<?xml version="1.0"?>\n<!DOCTYPE lolz [\n <!ENTITY lol "lol">\n <!ENTITY lol2 "&lol;&lol;&lol;">\n]>\n'
          '<robot name="&lol2;"/>\n')
XXE = '<?xml version="1.0"?>\n<!DOCTYPE r [<!ENTITY xxe SYSTEM "file:///etc/passwd">]>\n<robot name="&xxe;"/>\n'


@pytest.mark.parametrize("text", [LAUGHS, XXE, XXE.replace("DOCTYPE", "doctype"), '<!DOCTYPE r [\n]><robot/>'],
                         ids=["billion-laughs", "xxe", "lower-case", "empty-subset"])
def test_entity_declarations_are_refused_before_any_parser(text: str) -> None:
    with pytest.raises(ModelError, match="line 2 declares XML entities|line 1 declares XML entities"):
        parse_xml(text, "r.urdf")


def test_plain_xml_and_a_doctype_without_a_subset_parse() -> None:
    assert parse_xml('<?xml version="1.0"?>\n<!DOCTYPE robot>\n<robot name="r"/>', "r.urdf").get("name") == "r"
    assert check_xml_text("<robot/>", "r") == "<robot/>"


def test_malformed_xml_is_one_line_naming_the_file() -> None:
    with pytest.raises(ModelError, match=r"^r.urdf: not well-formed XML \(.*line 1.*\); fix the file$"):
        parse_xml("<robot><link></robot>", "r.urdf")


def test_a_file_is_read_bounded_and_checked(tmp_path: Path, monkeypatch) -> None:
    path = tmp_path / "x.urdf"
    path.write_text(XXE)
    with pytest.raises(ModelError, match="declares XML entities"):
        read_xml_text(path, "URDF")
    path.write_bytes(b"<robot>\xff</robot>")
    with pytest.raises(ModelError, match="not UTF-8"):
        read_xml_text(path, "URDF")
    monkeypatch.setenv("SYSID_MAX_INPUT_BYTES", "10")
    with pytest.raises(SysidError, match="input limit"):
        read_xml_text(path, "URDF")
