"""The two-way name map between ontology names and PDDL symbols."""

from __future__ import annotations

import pytest

from kitpipe.errors import PddlError
from kitpipe.pddl.names import NameMap, pddl_symbol


@pytest.mark.parametrize(
    ("name", "symbol"),
    [
        ("part_a_1", "part_a_1"),  # already a PDDL symbol: kept
        ("Part A.1", "part_a_1"),  # case folded, invalid characters replaced
        ("1st_tray", "o_1st_tray"),  # a symbol starts with a letter
        ("object", "object_"),  # a PDDL keyword
        ("goal", "goal_"),  # a section name, which unified-planning's writer would rename
    ],
)
def test_symbols(name: str, symbol: str) -> None:
    assert pddl_symbol(name) == symbol


def test_names_that_collide_in_pddl_get_distinct_symbols() -> None:
    names = NameMap.build(["Kit_1", "kit_1", "kit.1"])
    symbols = [names.symbol(n) for n in ("Kit_1", "kit_1", "kit.1")]
    assert len({s.lower() for s in symbols}) == 3
    for n in ("Kit_1", "kit_1", "kit.1"):
        assert names.name(names.symbol(n)) == n


def test_symbols_avoid_domain_names() -> None:
    names = NameMap.build(["robot"], taken=["Robot"])  # the type Robot
    assert names.symbol("robot") != "robot"


def test_lookup_is_case_insensitive_as_pddl() -> None:
    names = NameMap.build(["kit_tray_1"])
    assert names.name("KIT_TRAY_1") == "kit_tray_1"


def test_unknown_symbol_is_an_error() -> None:
    with pytest.raises(PddlError, match="names no ontology object"):
        NameMap.build(["a"]).name("b")


def test_a_map_that_is_not_one_to_one_is_refused() -> None:
    with pytest.raises(PddlError, match="not one to one"):
        NameMap((("a", "x"), ("b", "X")))
