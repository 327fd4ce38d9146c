"""NIST's text CRCL: reading (documented grammar and the 2013 program's), writing."""

from __future__ import annotations

import pytest

from kitpipe.crcl import (
    CloseGripper,
    CrclPose,
    Dwell,
    EndCanon,
    InitCanon,
    Message,
    MoveStraightTo,
    MoveThroughTo,
    MoveTo,
    OpenGripper,
    SetLengthUnits,
    SetRelativeAcceleration,
    StopMotion,
    Unreadable,
    iter_text_crcl,
    load_program,
    parse_text_crcl,
    render_text_crcl,
)
from tests.conftest import NIST_EXAMPLES

NIST = NIST_EXAMPLES
COMMANDS1 = NIST / "commands1"
DOWN = ((0.0, 0.0, -1.0), (1.0, 0.0, 0.0))


def names(text: str, compat: bool = False) -> list[str]:
    return [c.name for c in parse_text_crcl(text, compat=compat)]


@pytest.mark.parametrize("compat", [False, True])
def test_commands1_is_read_completely(compat: bool) -> None:
    program = load_program(COMMANDS1, compat=compat)
    kinds = [c.name for c in program]
    # counted by hand in the file: 41 commands, 17 of them MoveThroughTo
    assert len(kinds) == 41
    assert kinds.count("MoveThroughTo") == 17
    assert kinds.count("OpenGripper") == 7 and kinds.count("CloseGripper") == 6
    assert not any(isinstance(c, Unreadable) for c in program)
    first_move = program.commands[7]
    assert isinstance(first_move, MoveThroughTo)
    assert first_move.line == 9  # line 8 of the file is blank
    assert first_move.poses == (
        CrclPose((1.5, 1.0, 1.0), *DOWN),
        CrclPose((1.5, 1.0, 0.0001), *DOWN),
    )
    assert program.commands[-1] == EndCanon(2)
    assert program.commands[-1].line == 74


def test_line_numbers_and_unreadable_lines_do_not_stop_reading() -> None:
    text = "InitCanon()\n\nDwell(1.5)\nMoveStraightTo(87)\nFlyTo()\nEndCanon(0)\n"
    program = parse_text_crcl(text)
    assert [c.line for c in program] == [1, 3, 4, 5, 6]
    bad = [c for c in program if isinstance(c, Unreadable)]
    assert [b.text for b in bad] == ["MoveStraightTo(87)", "FlyTo()"]
    assert program.commands[1] == Dwell(1.5)


def test_documented_grammar_is_strict_about_trailing_text() -> None:
    assert names("Dwell(1.0) extra\n") == ["Unreadable"]
    assert names("OpenGripper(1)\n") == ["Unreadable"]
    assert names("Dwell(1.0\n") == ["Unreadable"]


def test_2013_program_accepts_a_number_without_closing_parenthesis() -> None:
    # sscanf(" ( %lf ) %s") returns 1 once the number is read and ')' does not follow
    assert parse_text_crcl("Dwell(1.0\n", compat=True).commands == (Dwell(1.0),)
    assert parse_text_crcl("Dwell( 2 ; junk\n", compat=True).commands == (Dwell(2.0),)
    # ... but not junk after the closing parenthesis
    assert names("Dwell(1.0) extra\n", compat=True) == ["Unreadable"]


def test_2013_program_matches_a_command_word_by_prefix() -> None:
    # strncmp(line, name, length of the word on the line)
    assert parse_text_crcl("Open()\n", compat=True).commands == (OpenGripper(),)
    assert parse_text_crcl("Close()\n", compat=True).commands == (CloseGripper(),)
    assert names("Open()\n") == ["Unreadable"]


def test_length_unit_names() -> None:
    # the documents name "mm"; the 2013 parser only knows "millimeter"
    assert parse_text_crcl('SetLengthUnits("mm")\n').commands == (SetLengthUnits("millimeter"),)
    assert names('SetLengthUnits("mm")\n', compat=True) == ["Unreadable"]
    for unit in ("meter", "millimeter", "inch"):
        for compat in (False, True):
            text = f'SetLengthUnits("{unit}")\n'
            assert parse_text_crcl(text, compat=compat).commands == (SetLengthUnits(unit),)
    assert names('SetLengthUnits("foot")\n') == ["Unreadable"]
    assert names('SetAngleUnits("grad")\n', compat=True) == ["Unreadable"]


def test_commands_only_documented_are_unreadable_for_the_2013_program() -> None:
    assert parse_text_crcl("StopMotion(1)\n").commands == (StopMotion(1),)
    assert names("StopMotion(1)\n", compat=True) == ["Unreadable"]
    assert names('SetCoordinateFrame("Workstation")\n') == ["SetCoordinateFrame"]


def test_move_through_to_with_poses_broken_anywhere_in_documented_grammar() -> None:
    text = (
        "MoveThroughTo({{{1,2,3},{0,0,-1},\n{1,0,0}}, {{4,5,6},{0,0,-1},{1,0,0}}}, 2)\n"
        "InitCanon()\n"
    )
    program = parse_text_crcl(text)
    assert program.commands == (
        MoveThroughTo((CrclPose((1.0, 2.0, 3.0), *DOWN), CrclPose((4.0, 5.0, 6.0), *DOWN))),
        InitCanon(),
    )
    assert program.commands[1].line == 3
    # the 2013 program wants exactly one pose per line, each line but the last ending in a comma
    assert names(text, compat=True) == ["Unreadable", "Unreadable", "InitCanon"]


def test_bad_move_through_to_is_one_parse_error_and_reading_goes_on() -> None:
    text = (
        "MoveThroughTo({ {{1,1,1}, {0,0,-1}, {1,0,0}},\n"
        "  {{2,2,2}, {0,0,-1}, {1,0,0}} }, 3)\n"  # says 3 poses, lists 2
        "Dwell(1)\n"
    )
    for compat in (False, True):
        program = parse_text_crcl(text, compat=compat)
        assert [c.name for c in program] == ["Unreadable", "Dwell"]
        assert program.commands[0].line == 1 and program.commands[1].line == 3
    unclosed = "MoveThroughTo({ {{1,1,1}, {0,0,-1}, {1,0,0}},\nDwell(1)\n"
    assert names(unclosed) == ["Unreadable", "Dwell"]


def test_message_and_pose_commands() -> None:
    text = 'Message("take part b")\nMoveTo({{-0.03, 1.62, -0.25}, {0, 0, 1}, {1, 0, 0}})\n'
    assert parse_text_crcl(text).commands == (
        Message("take part b"),
        MoveTo(CrclPose((-0.03, 1.62, -0.25), (0.0, 0.0, 1.0), (1.0, 0.0, 0.0))),
    )


def test_nist_test_plan_of_figure_11() -> None:
    # NIST.IR.7942 figure 11: "The MoveStraightTo(87) command in Figure 11 causes a parse error"
    text = (
        'InitCanon()\nSetLengthUnits("meter")\nCloseGripper()\nCloseToolChanger()\nDwell(1.7)\n'
        'Message("This message is false")\nSetRelativeSpeed(50.0)\nSetAbsoluteSpeed(3.8)\n'
        "MoveThroughTo({{{5,0,2}, {0,0,1}, {1,0,0}},\n    {{5,8,2}, {0,0,1}, {1,0,0}},\n"
        "    {{7,8,2}, {0,0,1}, {1,0,0}}}, 3)\nMoveStraightTo({{4,8,2}, {0,0,1}, {1,0,0}})\n"
        "MoveTo({{9,8,2}, {0,0,1}, {1,0,0}})\nOpenGripper()\nOpenToolChanger()\n"
        'SetAbsoluteAcceleration(0.95)\nSetAngleUnits("degree")\nSetEndAngleTolerance(1.3)\n'
        'SetEndPointTolerance(0.4)\nSetIntermediatePointTolerance(10.734)\nSetLengthUnits("mm")\n'
        "SetRelativeAcceleration(0.8)\nSetRelativeSpeed(0.75)\nSetRelativeAcceleration(-110)\n"
        "MoveStraightTo(87)\nEndCanon(2)\n"
    )
    program = parse_text_crcl(text)
    unreadable = [c for c in program if isinstance(c, Unreadable)]
    assert [u.text for u in unreadable] == ["MoveStraightTo(87)"]
    assert SetRelativeAcceleration(-110.0) in program.commands
    assert isinstance(program.commands[9], MoveStraightTo)
    assert len(program) == 24


@pytest.mark.parametrize("compat", [False, True])
def test_render_then_read_gives_the_same_commands(compat: bool) -> None:
    program = load_program(COMMANDS1)
    text = render_text_crcl(program)
    assert parse_text_crcl(text, compat=compat).commands == program.commands
    # NIST's own layout: one pose per line
    assert "MoveThroughTo({ {{1.5,1,1}, {0,0,-1}, {1,0,0}},\n  {{1.5,1,0.0001}" in text


def test_streaming_reader_takes_lines_lazily() -> None:
    def lines():
        yield "InitCanon()\n"
        for _ in range(3):
            yield "OpenGripper()\n"
        raise AssertionError("read too far")  # never reached: only four commands are taken

    it = iter_text_crcl(lines())
    taken = [next(it) for _ in range(4)]
    assert [c.name for c in taken] == ["InitCanon"] + ["OpenGripper"] * 3


@pytest.mark.parametrize("compat", [False, True])
def test_repeated_lines_read_the_same_each_time(compat: bool) -> None:
    # the reader remembers parsed lines; a repeated or unfinished command must not be confused
    block = "MoveThroughTo({ {{1,1,1}, {0,0,-1}, {1,0,0}},\n  {{2,2,2}, {0,0,-1}, {1,0,0}} }, 2)\n"
    text = block + "MoveThroughTo({ {{1,1,1}, {0,0,-1}, {1,0,0}},\nDwell(1)\n" + block + block
    program = parse_text_crcl(text, compat=compat).commands
    if compat:  # the 2013 parser reads the next line as a pose and loses it with the command
        assert [c.name for c in program] == ["MoveThroughTo", "Unreadable"] + ["MoveThroughTo"] * 2
        assert [c.line for c in program] == [1, 3, 5, 7]
        assert "Dwell(1)" in program[1].text  # type: ignore[attr-defined]
    else:
        assert [c.name for c in program] == [
            "MoveThroughTo", "Unreadable", "Dwell", "MoveThroughTo", "MoveThroughTo",
        ]  # fmt: skip
        assert [c.line for c in program] == [1, 3, 4, 5, 7]
    assert program[0] == program[-2] == program[-1]


@pytest.mark.parametrize("compat", [False, True])
def test_narrow_and_full_patterns_read_the_same(compat: bool) -> None:
    # the usual layout takes a narrow fast pattern, any other layout the full grammar
    tight = "MoveTo({{1.5,-2,3e-1}, {0,0,-1}, {1,0,0}})\nDwell(.5)\nSetRelativeSpeed(+8.)\n"
    loose = (
        "MoveTo( { {1.5 , -2,3e-1},{0, 0,-1} ,{1,0,0} } )\nDwell( .5 )\nSetRelativeSpeed( +8. )\n"
    )
    a = parse_text_crcl(tight, compat=compat).commands
    b = parse_text_crcl(loose, compat=compat).commands
    assert a == b
    assert a[0].pose.point == (1.5, -2.0, 0.3)  # type: ignore[attr-defined]
    assert (a[1].seconds, a[2].percent) == (0.5, 8.0)  # type: ignore[attr-defined]


@pytest.mark.parametrize("compat", [False, True])
@pytest.mark.parametrize("number", ["1.2.3", ".", "1e", "+-1", "1_0", "nan", "inf"])
def test_number_characters_that_are_no_number_are_unreadable(compat: bool, number: str) -> None:
    text = f"MoveTo({{{{{number},1,1}}, {{0,0,-1}}, {{1,0,0}}}})\nDwell({number})\n"
    program = parse_text_crcl(text, compat=compat).commands
    assert program[0].name == "Unreadable"
    # the 2013 program reads a number that a character other than ")" follows (Dwell(1.2.3)
    # is Dwell(1.2)); "nan" and "inf" are no number in either grammar
    unreadable = not compat or number in (".", "+-1", "nan", "inf")
    assert (program[1].name == "Unreadable") == unreadable


@pytest.mark.parametrize("compat", [False, True])
@pytest.mark.parametrize(
    ("tight", "loose", "point", "z_axis", "x_axis"),
    [
        # NIST's usual axes, written as in commands1
        ("MoveTo({{1,2,3}, {0,0,-1}, {1,0,0}})", "MoveTo( {{1,2,3},{0,0,-1},{1,0,0}} )",
         (1.0, 2.0, 3.0), (0.0, 0.0, -1.0), (1.0, 0.0, 0.0)),
        # other axes, and the usual ones without the space
        ("MoveStraightTo({{-1.5,0,2e3}, {0,0,1}, {0,1,0}})",
         "MoveStraightTo( { {-1.5, 0, 2e3}, {0, 0, 1}, {0, 1, 0} } )",
         (-1.5, 0.0, 2000.0), (0.0, 0.0, 1.0), (0.0, 1.0, 0.0)),
        ("MoveTo({{.5,+1,-0}, {0,0,-1},{1,0,0}})", "MoveTo({ {.5,+1,-0} , {0,0,-1},{1,0,0}})",
         (0.5, 1.0, -0.0), (0.0, 0.0, -1.0), (1.0, 0.0, 0.0)),
    ],
)  # fmt: skip
def test_whole_line_pattern_and_full_grammar_read_poses_the_same(
    compat: bool, tight: str, loose: str, point: tuple, z_axis: tuple, x_axis: tuple
) -> None:
    # the first line of each pair takes the whole-line fast pattern, the second the full grammar
    a = parse_text_crcl(tight + "\n" + tight + "\n", compat=compat).commands
    b = parse_text_crcl(loose + "\n", compat=compat).commands
    assert a[0] == a[1] == b[0]
    assert [c.line for c in a] == [1, 2]
    pose = a[0].pose  # type: ignore[attr-defined]
    assert (pose.point, pose.z_axis, pose.x_axis) == (point, z_axis, x_axis)
    assert str(pose.point[2]) == str(point[2])  # the sign of a zero is kept


@pytest.mark.parametrize("compat", [False, True])
def test_an_unreadable_line_keeps_its_own_text(compat: bool) -> None:
    # lines that differ only in white space are different lines: each is reported as written
    text = "InitCanon()\nDwell(x)\n  Dwell(x)\nDwell(x)  \nDwell(x)\n"
    program = parse_text_crcl(text, compat=compat).commands
    unreadable = [c for c in program if isinstance(c, Unreadable)]
    assert [c.text for c in unreadable] == ["Dwell(x)", "  Dwell(x)", "Dwell(x)  ", "Dwell(x)"]
    assert [c.line for c in unreadable] == [2, 3, 4, 5]
