"""Readers: SALBP .IN2 and .alb as published, TSPLIB .sop, our .struct format, and their errors."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from kitpipe.assembly.formats import (
    load_structure,
    parse_in2,
    parse_structure,
    render_structure,
)
from kitpipe.errors import SequencingError
from tests.conftest import SALBP

DATA = Path(__file__).resolve().parents[1] / "data" / "assembly"
SALBP_FILES = sorted(SALBP.iterdir())


def test_in2_bowman_as_published() -> None:
    s = load_structure(SALBP / "BOWMAN8.IN2")
    # read by eye from the file: 8 tasks, their times, 8 pairs, then '-1,-1' and a citation
    assert [p.id for p in s.pieces] == list(range(1, 9))
    assert [p.time for p in s.pieces] == [11, 17, 9, 5, 8, 12, 10, 3]
    assert s.precedences == ((1, 2), (2, 3), (2, 4), (3, 5), (3, 6), (4, 6), (5, 7), (6, 8))


def test_alb_instance_as_published() -> None:
    s = load_structure(SALBP / "instance_n=20_1.alb")
    assert len(s.pieces) == 20
    assert s.pieces[0].time == 142 and s.pieces[19].time == 186
    assert s.precedences[0] == (1, 6) and s.precedences[-1] == (15, 19)
    assert dict(s.extra)["order strength"] == "0,268"
    assert dict(s.extra)["cycle time"] == "1000"


@pytest.mark.parametrize("path", SALBP_FILES, ids=lambda p: p.name)
def test_every_salbp_file_reads_every_pair(path: Path) -> None:
    text = path.read_text()
    relations = text.split("<precedence relations>")[-1]  # .alb: "0,268" elsewhere is a number
    pairs = [tuple(map(int, m)) for m in re.findall(r"^\s*(\d+),(\d+)\s*$", relations, flags=re.M)]
    s = load_structure(path)
    assert list(s.precedences) == pairs
    assert len(s.pieces) == int(re.search(r"\d+", text).group())  # type: ignore[union-attr]


def test_in2_with_lf_and_crlf_read_the_same() -> None:
    crlf = (SALBP / "JACKSON.IN2").read_text()
    assert "\r\n" in (SALBP / "JACKSON.IN2").read_bytes().decode()
    assert parse_in2(crlf.replace("\r\n", "\n")).precedences == parse_in2(crlf).precedences


def test_in2_cycle_names_the_pieces() -> None:
    with pytest.raises(SequencingError) as err:
        load_structure(DATA / "cycle.IN2")
    message = str(err.value)
    assert "cycle" in message and "cycle.IN2" in message
    assert re.search(r"(1|2|3) -> (1|2|3) -> (1|2|3) -> \1", message)


def test_in2_unknown_task_gives_file_and_line() -> None:
    with pytest.raises(SequencingError, match=r"unknown.IN2:7: task 9 is not in 1..4"):
        load_structure(DATA / "unknown.IN2")


def test_in2_without_terminator_is_an_error() -> None:
    with pytest.raises(SequencingError, match="-1,-1"):
        parse_in2("2\n1\n1\n1,2\n", path="x.IN2")


def test_sop_precedences_and_costs() -> None:
    s = load_structure(DATA / "small.sop")
    assert s.name == "small5.sop"
    # -1 in row i, column j: j must come before i
    assert set(s.precedences) == {(1, 2), (1, 3), (2, 3), (1, 4), (1, 5), (2, 5), (3, 5), (4, 5)}
    assert s.costs is not None and s.costs[1][3] == 1 and s.costs[3][2] == 6


def test_struct_format_reads_names_times_and_points() -> None:
    s = load_structure(DATA / "tower.struct")
    assert s.name == "tower"
    assert s.ids == ("post-a", "post-b", "beam", "cap")
    assert s.pieces[2].time == 3 and s.pieces[2].position == (0.5, 0.0, 1.05)
    assert set(s.precedences) == {("post-a", "beam"), ("post-b", "beam"), ("beam", "cap")}


def test_struct_roundtrip() -> None:
    s = load_structure(DATA / "tower.struct")
    again = parse_structure(render_structure(s))
    assert again.pieces == s.pieces and set(again.precedences) == set(s.precedences)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("piece 1\npiece 2 on 3\n", r"x.struct:2: piece 2 rests on unknown piece 3"),
        ("piece 1\npiece 1\n", r"x.struct:2: piece 1 already defined on line 1"),
        ("piece 1 colour red\n", r"x.struct:1: .*expected one of on, time"),
        ("piece 1 time fast\n", r"x.struct:1: expected a number for time"),
        ("pieces 1\n", r"x.struct:1: expected 'structure'"),
        ("# nothing\n", r"x.struct: no 'piece' line"),
        (
            "piece a on c\npiece b on a\npiece c on b\n",
            r"x.struct:\d: precedence cycle: (a|b|c) -> ",
        ),
    ],
)
def test_struct_errors(text: str, expected: str) -> None:
    with pytest.raises(SequencingError, match=expected):
        parse_structure(text, path="x.struct")


def test_missing_file_is_a_clear_error() -> None:
    with pytest.raises(SequencingError, match="cannot read file"):
        load_structure(DATA / "does-not-exist.struct")


def test_in2_missing_task_times_says_which() -> None:
    with pytest.raises(
        SequencingError, match=r"x.IN2:3: unexpected end of file, expected the time of task 3"
    ):
        parse_in2("3\n5\n6\n", path="x.IN2")


def test_alb_without_precedences_is_an_error() -> None:
    with pytest.raises(SequencingError, match=r"missing section <precedence relations>"):
        load_structure_text("<number of tasks>\n2\n<task times>\n1 3\n2 4\n<end>\n", "x.alb")


def load_structure_text(text: str, name: str):  # type: ignore[no-untyped-def]
    from kitpipe.assembly.formats import parse_any

    return parse_any(text, path=name)
