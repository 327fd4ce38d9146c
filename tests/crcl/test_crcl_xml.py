"""CRCL XML programs: validated reading, mapping onto the command model, writing."""

from __future__ import annotations

import pytest
from lxml import etree

from kitpipe.crcl import (
    CloseGripper,
    CrclPose,
    EndCanon,
    InitCanon,
    MoveStraightTo,
    OpenGripper,
    SetRelativeAcceleration,
    SetRelativeSpeed,
    Unreadable,
    detect_format,
    load_program,
    parse_crcl_xml,
    parse_text_crcl,
    render_crcl_xml,
)
from kitpipe.crcl.xml import crcl_program_schema
from kitpipe.errors import CrclParseError
from tests.conftest import NIST_EXAMPLES

NIST = NIST_EXAMPLES


def test_program_example_is_the_twin_of_commands1() -> None:
    xml = load_program(NIST / "programExample.xml")
    text = load_program(NIST / "commands1")
    assert xml.format == "xml" and text.format == "text"
    assert len(xml) == len(text) == 41
    # EndCanon carries no reason in CRCL XML; every other command is the same
    assert xml.commands[:-1] == text.commands[:-1]
    assert xml.commands[-1] == EndCanon(0) and text.commands[-1] == EndCanon(2)
    # SetEndEffector 0 opens, 1 closes (grips): commands1 opens first, then closes
    assert xml.commands[6] == OpenGripper() and xml.commands[8] == CloseGripper()
    # relative fraction 0.80 becomes 80 percent
    assert xml.commands[3] == SetRelativeAcceleration(80.0)


def test_commands_the_viewer_cannot_simulate_become_unreadable() -> None:
    program = load_program(NIST / "programAll.xml")
    bad = {c.text for c in program if isinstance(c, Unreadable)}
    assert {"ActuateJoints", "SetForceUnits", "MoveScrew"} <= bad
    assert "MoveThroughTo" not in bad and "Dwell" not in bad
    assert isinstance(program.commands[0], InitCanon)
    assert all(c.line > 0 for c in program)


def test_invalid_program_is_reported_with_its_line() -> None:
    text = (
        '<?xml version="1.0"?>\n<CRCLProgram>\n  <InitCanon><CommandID>1</CommandID></InitCanon>\n'
        "  <Bogus/>\n  <EndCanon><CommandID>2</CommandID></EndCanon>\n</CRCLProgram>\n"
    )
    with pytest.raises(CrclParseError) as err:
        parse_crcl_xml(text, source="bad.xml")
    assert err.value.line == 4 and "bad.xml:4" in str(err.value)
    with pytest.raises(CrclParseError) as err2:
        parse_crcl_xml("<CRCLProgram><InitCanon>", source="cut.xml")
    assert "not well-formed" in str(err2.value)


def test_written_xml_is_valid_and_reads_back() -> None:
    program = load_program(NIST / "commands1")
    text = render_crcl_xml(program)
    doc = etree.fromstring(text.encode())
    assert crcl_program_schema().validate(doc), crcl_program_schema().error_log
    back = parse_crcl_xml(text)
    assert back.commands[:-1] == program.commands[:-1]


def test_writer_refuses_what_xml_cannot_express() -> None:
    with pytest.raises(CrclParseError, match="start with InitCanon"):
        render_crcl_xml(parse_text_crcl("OpenGripper()\nEndCanon(0)\n"))
    with pytest.raises(CrclParseError, match="no CRCL XML form"):
        render_crcl_xml(parse_text_crcl("InitCanon()\nSetRelativeSpeed(150)\nEndCanon(0)\n"))
    with pytest.raises(CrclParseError, match="no CRCL XML form"):
        render_crcl_xml(parse_text_crcl("InitCanon()\nFly()\nEndCanon(0)\n"))


def test_straight_moves_and_relative_speed_round_trip() -> None:
    text = (
        "InitCanon()\nSetRelativeSpeed(25)\nMoveStraightTo({{1,2,3},{0,0,-1},{0,1,0}})\n"
        "EndCanon(0)\n"
    )
    back = parse_crcl_xml(render_crcl_xml(parse_text_crcl(text)))
    assert back.commands[1] == SetRelativeSpeed(25.0)
    assert back.commands[2] == MoveStraightTo(
        CrclPose((1.0, 2.0, 3.0), (0.0, 0.0, -1.0), (0.0, 1.0, 0.0))
    )


def test_format_detection() -> None:
    assert detect_format(b"\xef\xbb\xbf  <?xml version='1.0'?>") == "xml"
    assert detect_format("\n  <CRCLProgram>") == "xml"
    assert detect_format("InitCanon()\n") == "text"
